//! TODO(llm): being built.
