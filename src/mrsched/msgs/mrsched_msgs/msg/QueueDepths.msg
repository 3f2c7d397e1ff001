# The server's outgoing queues: connections, the longest queue, all queued messages, messages dropped so far.
uint32 connections
uint32 max
uint32 total
uint32 dropped
