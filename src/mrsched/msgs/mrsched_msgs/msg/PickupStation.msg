# A pickup station: its loading cells and its shelf.
uint32 id
string name
Cell[] cells
Cell[] shelf
