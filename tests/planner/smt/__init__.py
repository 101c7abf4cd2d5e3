"""SMT encodings against a brute-force oracle."""
