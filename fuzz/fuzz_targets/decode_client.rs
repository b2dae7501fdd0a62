//! `shared::protocol::decode_client` on arbitrary bytes: the text of a frame as it could
//! arrive (the bytes when they are UTF-8, else their lossy decoding, as a server would see
//! after a lossy conversion). It must never panic; a refusal is a short reason; a message it
//! takes re-serialises and decodes to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shared::protocol::decode_client;

fn check(text: &str) {
    match decode_client(text) {
        Ok(m) => {
            let again = serde_json::to_string(&m).expect("a decoded message serialises");
            match decode_client(&again) {
                Ok(back) => assert_eq!(back, m, "{text:?} -> {again}"),
                Err(r) => panic!("{text:?} decoded, but its re-serialisation {again} is refused: {r}"),
            }
        }
        Err(r) => assert!(r.starts_with("invalid ") && r.len() <= 512, "reason {r:?}"),
    }
}

fuzz_target!(|data: &[u8]| {
    match std::str::from_utf8(data) {
        Ok(s) => check(s),
        Err(_) => check(&String::from_utf8_lossy(data)),
    }
});
