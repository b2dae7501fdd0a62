use super::*;

#[test]
fn window_and_decimation_keep_extremes() {
    // 10 000 points over 100 s with one spike at t = 50 s; a 60 s window ending at 90 s.
    let s: VecDeque<[f64; 2]> = (0..10_000)
        .map(|i| {
            let t = i as f64 / 100.0;
            [t, if i == 5000 { 100.0 } else { (t).sin() }]
        })
        .collect();
    let w = window_points(&s, 30.0, 90.0, 1200);
    println!("window 30-90 s: {} points, first t {}, last t {}", w.len(), w[0][0], w[w.len() - 1][0]);
    assert!(w.len() <= 1202 && w.len() >= 1000);
    assert!(w[0][0] >= 30.0 && w[w.len() - 1][0] <= 90.0);
    assert!(w.windows(2).all(|p| p[0][0] <= p[1][0]), "time order kept");
    assert!(w.iter().any(|p| p[1] == 100.0), "the spike survives decimation");
    let small = window_points(&s, 89.5, 90.0, 1200);
    assert_eq!(small.len(), 51);
    assert!(window_points(&s, 200.0, 300.0, 1200).is_empty());
}

/// Every mark of a small range gets its own label: ±0.5 deg/s reads "-0.5 0.0 0.5", not "0 0 -0".
#[test]
fn tick_labels_keep_the_decimals_of_the_step() {
    let marks = nice_marks(GridInput { bounds: (-0.7, 0.7), base_step_size: 0.01 });
    let labels: Vec<String> = marks.iter().map(|m| tick_label(*m, &(-0.7..=0.7))).collect();
    println!("marks over ±0.7: {labels:?}");
    let unique: std::collections::HashSet<&String> = labels.iter().collect();
    assert_eq!(unique.len(), labels.len(), "two marks share a label: {labels:?}");
    assert!(labels.iter().all(|l| l != "-0" && l != "-0.0"));
    let big = GridMark { value: 1500.0, step_size: 500.0 };
    assert_eq!(tick_label(big, &(0.0..=2000.0)), "1500");
    let tiny = GridMark { value: -0.02, step_size: 0.01 };
    assert_eq!(tick_label(tiny, &(-0.05..=0.05)), "-0.02");
}

#[test]
fn y_marks_step_by_one_two_five() {
    let m = nice_marks(GridInput { bounds: (-120.0, 3100.0), base_step_size: 1.0 });
    let v: Vec<f64> = m.iter().map(|g| g.value).collect();
    println!("marks for -120..3100 rpm: {v:?}");
    assert_eq!(v, vec![0.0, 1000.0, 2000.0, 3000.0]);
    let m = nice_marks(GridInput { bounds: (88.0, 92.0), base_step_size: 0.1 });
    assert_eq!(m.len(), 5, "88..92 deg in steps of 1");
}

#[test]
fn a_jump_in_time_breaks_the_line() {
    let pts: Vec<[f64; 2]> =
        (0..10).map(|i| [i as f64 * 0.05, 0.0]).chain((0..10).map(|i| [30.0 + i as f64 * 0.05, 1.0])).collect();
    let segs = segments(&pts, 1.0);
    println!(
        "20 points with a 29.55 s jump: {} segments of {:?} points",
        segs.len(),
        segs.iter().map(Vec::len).collect::<Vec<_>>()
    );
    assert_eq!(segs.len(), 2);
    assert!(segments(&[], 1.0).is_empty());
}
