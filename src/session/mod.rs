//! TODO(session): being built.
