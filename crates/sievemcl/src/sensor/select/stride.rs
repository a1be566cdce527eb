//! amcl's `max_beams` strides: every `s`-th candidate, `s` from the candidates' count.

/// amcl's rule for the beam and likelihood_field models (`amcl_laser.cpp`): the candidates at
/// positions `0, s, 2s, …` with `s = max(1, (n − 1) / (max_beams − 1))` in integer division,
/// `n` the number of candidates ([`BeamSelection::Stride`](super::BeamSelection::Stride)).
pub(super) fn floor(candidates: &[usize], max_beams: usize) -> Vec<usize> {
    let n = candidates.len();
    let step = if max_beams >= 2 { n.saturating_sub(1) / (max_beams - 1) } else { 1 };
    candidates.iter().copied().step_by(step.max(1)).collect()
}

/// amcl's rule for the likelihood_field_prob model: positions `0, s, 2s, …` with
/// `s = max(1, ceil(n / max_beams))`
/// ([`BeamSelection::StrideCeil`](super::BeamSelection::StrideCeil)).
pub(super) fn ceil(candidates: &[usize], max_beams: usize) -> Vec<usize> {
    let step = candidates.len().div_ceil(max_beams.max(1));
    candidates.iter().copied().step_by(step.max(1)).collect()
}

#[cfg(test)]
mod tests {
    use crate::sensor::BeamSelection;
    use crate::testing::scan_along;

    #[test]
    fn stride_follows_amcl_integer_division() {
        // 10 beams, max_beams 4: step = (10 - 1) / (4 - 1) = 3 -> 0, 3, 6, 9.
        let s = scan_along(vec![1.0; 10], 0.0, 0.1);
        assert_eq!(BeamSelection::Stride { max_beams: 4 }.select(&s), vec![0, 3, 6, 9]);
        // max_beams 3: step = 9 / 2 = 4 -> 0, 4, 8.
        assert_eq!(BeamSelection::Stride { max_beams: 3 }.select(&s), vec![0, 4, 8]);
        // More beams asked than exist: step 9 / 19 = 0 -> clamped to 1 (amcl's LF guard).
        assert_eq!(BeamSelection::Stride { max_beams: 20 }.select(&s).len(), 10);
        // Prob rule: ceil(10 / 4) = 3 -> 0, 3, 6, 9; ceil(10 / 3) = 4 -> 0, 4, 8.
        assert_eq!(BeamSelection::StrideCeil { max_beams: 4 }.select(&s), vec![0, 3, 6, 9]);
        assert_eq!(BeamSelection::StrideCeil { max_beams: 3 }.select(&s), vec![0, 4, 8]);
        assert!(BeamSelection::stride(1).is_err());
    }
}
