"""LTLf parser, semantics, monitor and automaton."""
