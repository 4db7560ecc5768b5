//! TODO(validate): being built.
