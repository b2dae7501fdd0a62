use super::*;

#[test]
fn every_plotted_channel_is_a_stored_one() {
    let g = groups();
    assert_eq!(g.len(), N_GROUPS);
    let all = Channel::all();
    let plotted: usize = g.iter().map(|(_, _, _, c, _)| c.len()).sum();
    println!("{} plots, {plotted} lines, {} stored channels", g.len(), all.len());
    assert!(g.iter().flat_map(|(_, _, _, c, _)| c).all(|c| all.contains(c)));
    assert_eq!(plotted, all.len(), "every stored channel has a plot");
}
