//! TODO(tui): being built.
