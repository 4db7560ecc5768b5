//! TODO(cache): being built.
