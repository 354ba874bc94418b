,N0b
