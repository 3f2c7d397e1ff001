# A group order κ: group indices, the first served first.
int32[] kappa
