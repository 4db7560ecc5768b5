//! TODO(search): being built.
