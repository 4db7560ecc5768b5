//! Facade: parse, ground, search, validate. Being built.
