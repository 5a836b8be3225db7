#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    ev_plant::fuzzing::measured_log(data);
});
