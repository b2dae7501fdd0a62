use super::*;

#[test]
fn an_empty_folder_gets_the_demo_session_and_a_full_one_nothing() {
    let dir = std::env::temp_dir().join(format!("iacs-demo-session-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let made = record_if_empty(&dir).expect("demo session").expect("recorded into an empty folder");
    let name = made.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let s = crate::session::Session::open(&made).expect("a readable session");
    let frames: Vec<shared::telemetry::Telemetry> = s
        .messages_as::<shared::telemetry::Telemetry>("/telemetry")
        .expect("/telemetry")
        .filter_map(|m| m.ok().map(|m| m.1))
        .collect();
    let last_t = frames.last().map_or(0.0, |t| t.t_s);
    println!("demo session {name}: {} telemetry frames up to t = {last_t:.2} s", frames.len());
    assert!(name.starts_with("demo-stabilize-") && name.ends_with(".mcap"), "{name}");
    assert!(last_t > 59.0, "the whole 60-s experiment");
    assert_eq!(record_if_empty(&dir).expect("second call"), None, "not again once there is one");
    let _ = std::fs::remove_dir_all(&dir);
}
