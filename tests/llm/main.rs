//! LLM plumbing against a local HTTP server started inside each test (127.0.0.1:0 only): the
//! Anthropic and OpenAI wire formats, replies modelled on the seed's published JSON, and the
//! fault matrix (refused, timeout, 429 with and without retry-after, 500, 503, malformed,
//! truncated, empty, wrong schema, hallucinated names, several-MB reply, cancellation), with the
//! exchange log checked and the key never leaking.
//!
//! One test binary, one module per concern; `support` holds the server and the shared helpers.

mod config;
mod faults;
mod perceive;
mod prompts;
mod replay;
mod replies;
mod secrets;
mod support;
mod threads;
mod through_the_loop;
mod wire;
