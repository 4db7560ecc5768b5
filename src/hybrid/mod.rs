//! TODO(hybrid): being built.
