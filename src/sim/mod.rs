//! TODO(sim): being built.
