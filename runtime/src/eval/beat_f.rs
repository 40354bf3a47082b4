//! Beat-tracking accuracy as the field scores it: mir_eval's F-measure, each estimated beat
//! matched to at most one reference beat within a window (±70 ms by convention).

/// The F-measure of `estimated` beat times against `reference` (seconds), one-to-one
/// matches within `window_s`; 0 when either is empty.
pub fn f_measure(reference: &[f64], estimated: &[f64], window_s: f64) -> f64 {
    if reference.is_empty() || estimated.is_empty() {
        return 0.0;
    }
    let mut used = vec![false; estimated.len()];
    let mut hits = 0;
    for r in reference {
        let best = estimated
            .iter()
            .enumerate()
            .filter(|(j, e)| !used[*j] && (*e - r).abs() <= window_s)
            .min_by(|a, b| (a.1 - r).abs().total_cmp(&(b.1 - r).abs()));
        if let Some((j, _)) = best {
            used[j] = true;
            hits += 1;
        }
    }
    let precision = hits as f64 / estimated.len() as f64;
    let recall = hits as f64 / reference.len() as f64;
    if hits == 0 {
        0.0
    } else {
        2.0 * precision * recall / (precision + recall)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_one_to_one_inside_the_window() {
        let truth = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(f_measure(&truth, &truth, 0.07), 1.0);
        // Every other beat: precision 1, recall 1/2.
        assert!((f_measure(&truth, &[1.0, 3.0], 0.07) - 2.0 / 3.0).abs() < 1e-12);
        // Two estimates near one beat count once.
        let doubled = [1.0, 1.03, 2.0, 3.0, 4.0];
        assert!((f_measure(&truth, &doubled, 0.07) - 2.0 * 0.8 / 1.8).abs() < 1e-12);
        assert_eq!(f_measure(&truth, &[1.1, 2.1], 0.07), 0.0);
        assert_eq!(f_measure(&[], &truth, 0.07), 0.0);
    }
}
