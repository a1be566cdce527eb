//! The adaptive beam sieve (paper eq. 13, NOTES §3): the name of the project. A beam is kept
//! only if its end point lies farther than `d` from the end point of the last kept beam, so
//! that the kept beams are spread evenly over the surfaces the scan sees, not over its angles.

use crate::sensor::{BeamStatus, LaserScan};

/// Paper eq. 13 over `candidates`: see [`BeamSelection::Sieve`](super::BeamSelection::Sieve).
pub(super) fn sieve(scan: &LaserScan, candidates: &[usize], d: f64) -> Vec<usize> {
    let status = scan.status();
    if d == 0.0 {
        return scan.valid_beams(candidates);
    }
    let d2 = d * d;
    let mut out = Vec::with_capacity(candidates.len());
    let mut last: Option<(f64, f64)> = None;
    for &k in candidates {
        if status[k] != BeamStatus::Valid {
            continue;
        }
        let e = scan.endpoint_in_laser(k);
        let accept = match last {
            None => true,
            // Squared distances compare exactly like distances and avoid a sqrt per beam.
            Some((lx, ly)) => (e.0 - lx).powi(2) + (e.1 - ly).powi(2) > d2,
        };
        if accept {
            out.push(k);
            last = Some(e);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::sensor::BeamSelection;
    use crate::testing::scan_along;

    #[test]
    fn sieve_by_hand() {
        // Beams along +x, +y, -x, -y (increment π/2) plus a repeat of +x.
        // Ranges: 1, 1, 1, NaN, 1.05 (beam 4 points at angle 2π ≡ +x).
        // End points: e0 = (1,0), e1 = (0,1), e2 = (-1,0), e3 invalid, e4 = (1.05, 0).
        // d = 1.5: e0 accepted; |e1 - e0| = √2 ≈ 1.414 <= 1.5 rejected; |e2 - e0| = 2 > 1.5
        // accepted (reference is now e2); e3 skipped; |e4 - e2| = 2.05 accepted.
        let s = scan_along(vec![1.0, 1.0, 1.0, f32::NAN, 1.05], 0.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(BeamSelection::Sieve { d: 1.5 }.select(&s), vec![0, 2, 4]);
        // d = 1.0: e1 accepted (1.414 > 1); |e2 - e1| = 1.414 accepted; |e4 - e2| = 2.05.
        assert_eq!(BeamSelection::Sieve { d: 1.0 }.select(&s), vec![0, 1, 2, 4]);
        // d = 2.1: e0 only (|e2 - e0| = 2, |e4 - e0| = 0.05).
        assert_eq!(BeamSelection::Sieve { d: 2.1 }.select(&s), vec![0]);
    }

    #[test]
    fn sieve_reference_is_last_kept_not_last_seen() {
        // Beams all along +x (increment 2π), ranges 0, 0.3, 0.6, 0.9: with d = 0.5 a
        // "last seen" reference would reject everything after beam 0 (steps of 0.3); the
        // last-kept reference accepts 0.6 (0.6 > 0.5 from 0.0), then 0.9 is 0.3 from 0.6.
        let s = scan_along(vec![0.0, 0.3, 0.6, 0.9], 0.0, std::f64::consts::TAU);
        assert_eq!(BeamSelection::Sieve { d: 0.5 }.select(&s), vec![0, 2]);
    }

    #[test]
    fn d_zero_is_all_and_skips_bad_beams() {
        let ranges = vec![1.0, f32::NAN, 10.0, f32::INFINITY, 2.0, -1.0, 3.0, f32::NEG_INFINITY];
        let s = scan_along(ranges, -1.0, 0.01);
        let all = BeamSelection::All.select(&s);
        assert_eq!(all, vec![0, 4, 6]);
        assert_eq!(BeamSelection::Sieve { d: 0.0 }.select(&s), all);
        assert_eq!(BeamSelection::All.select_with_max_range(&s), vec![0, 2, 3, 4, 6]);
        // The sieve never takes a max-range reading, not even as a reference.
        assert_eq!(BeamSelection::Sieve { d: 0.0 }.select_with_max_range(&s), vec![0, 4, 6]);
    }
}
