//! `platform::hardware::remote::protocol::decode` on arbitrary bytes: one line from a rig
//! (docs/rig-protocol.md). It must never panic; a refusal is a short reason; a message it takes
//! re-encodes to one line that decodes to the same message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use platform::hardware::remote::protocol::check_decode_property;

fuzz_target!(|data: &[u8]| {
    if let Err(why) = check_decode_property(data) {
        panic!("{why}");
    }
});
