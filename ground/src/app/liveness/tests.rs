use super::*;

const T0: f64 = 1.8e9;

fn ns(t: f64) -> u64 {
    (t * 1e9) as u64
}

#[test]
fn a_page_drawing_fresh_frames_often_is_live() {
    let mut l = Liveness::default();
    let mut last = LiveAge::default();
    for k in 0..60 {
        let now = T0 + k as f64 * 0.05;
        // Each frame drawn 30 ms after its tick, 20 draws a second.
        last = l.on_draw(now, Some((k as f64 * 0.05, ns(now - 0.03))), 20.0);
    }
    println!("fresh frames at 20 Hz: {last:?}");
    assert!(!last.stale);
    assert!((last.lag_s.unwrap_or(9.0) - 0.03).abs() < 1e-6);
}

#[test]
fn fresh_frames_drawn_less_than_once_a_second_are_behind() {
    let mut l = Liveness::default();
    let mut last = LiveAge::default();
    for k in 0..5 {
        let now = T0 + k as f64 * 1.25;
        last = l.on_draw(now, Some((k as f64, ns(now - 0.05))), 20.0);
    }
    println!("fresh frames drawn every 1.25 s: {last:?}");
    assert!(last.stale, "each stays on screen for 1.25 s");
    assert!(last.behind_s.unwrap_or(0.0) > 1.25);
}

#[test]
fn an_old_frame_is_behind_and_a_caught_up_page_stops_warning() {
    let mut l = Liveness::default();
    let a = l.on_draw(T0, Some((10.0, ns(T0 - 12.0))), 20.0);
    println!("a frame 12 s old: {a:?}, said as {}", lag_words(a.lag_s.unwrap_or(0.0)));
    assert!(a.stale && lag_words(a.lag_s.unwrap_or(0.0)) == "12 s");
    let mut last = a;
    for k in 1..=60 {
        let now = T0 + k as f64 * 0.05;
        last = l.on_draw(now, Some((22.0 + k as f64 * 0.05, ns(now - 0.02))), 20.0);
    }
    println!("3 s later at 20 Hz: {last:?}");
    assert!(!last.stale);
}

#[test]
fn frames_without_a_wall_time_and_clocks_behind_are_not_stale() {
    let mut l = Liveness::default();
    let a = l.on_draw(T0, Some((3.0, 0)), 20.0);
    assert_eq!((a.rig_t_s, a.lag_s, a.stale), (Some(3.0), None, false));
    let b = l.on_draw(T0 + 0.05, Some((3.05, ns(T0 + 5.0))), 20.0);
    println!("a platform clock 5 s ahead: {b:?}");
    assert_eq!(b.lag_s, Some(0.0));
    assert!(!b.stale);
    assert_eq!(l.on_draw(T0 + 0.1, None, 20.0), LiveAge::default());
}

#[test]
fn a_page_that_stays_behind_asks_for_fewer_frames_then_for_its_rate_again() {
    let mut g = RateGovernor::default();
    let mut asked = Vec::new();
    for k in 0..40 {
        let now = T0 + k as f64;
        if let Some(r) = g.update(now, k < 20, 20.0) {
            asked.push((k, r));
        }
    }
    println!("rates asked (second, Hz): {asked:?}");
    assert_eq!(asked.first(), Some(&(3, 10.0)), "halved after 3 s behind");
    assert!(asked.iter().any(|a| a.1 == MIN_RATE_HZ), "down to the floor");
    assert!(asked.iter().any(|a| a.0 >= 30 && a.1 > MIN_RATE_HZ), "back up after 10 s live");
    let mut g2 = RateGovernor::default();
    assert!((0..100).all(|k| g2.update(T0 + k as f64, false, 20.0).is_none()), "a live page keeps its rate");
}
