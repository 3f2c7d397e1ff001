"""The live supervisor console: a warehouse run on the rosbridge hub, paced to the wall clock, with overrides."""
