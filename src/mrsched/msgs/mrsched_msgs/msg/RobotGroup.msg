# A group Ψ of mobile robots: its parking cells and its robots (0-based).
uint32 id
string name
Cell[] parking
uint32[] robots
