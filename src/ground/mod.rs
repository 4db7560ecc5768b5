//! TODO(ground): being built.
