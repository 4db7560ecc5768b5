//! The session-file reader (JSON lines; a truncated last line is tolerated).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = cogent::session::reader::parse_session("fuzz.jsonl".as_ref(), data);
});
