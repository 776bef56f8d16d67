//! Scenario parsing and validation: any text is a scenario or a list of problems, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = formation_scenario::Scenario::from_str(text, std::path::Path::new("fuzz.toml"));
    }
});
