//! `threads: 0`: which runner each update takes, the calling thread alone or the filter's team,
//! chosen by how long recent updates took on each.
//!
//! Parallel loops pay back their hand-offs only when the helpers are at hand: back to back on
//! an idle machine two threads run an update of 5000 particles × 60 beams about 1.3× faster
//! than one, but after a pause of 10–100 ms (a robot's scans) the helpers have gone to sleep
//! and their caches are cold, and with another process on a core the helper waits for it, so
//! that one thread then matched or beat two (issue 26: the 99th percentile 11.1 against 6.1 ms
//! with a neighbour spinning). No count fixed ahead suits every machine and load, so the
//! default measures: it runs on one side, and every [`PROBE_EVERY`] updates (or at once when
//! the side in use slows by [`SLOWDOWN`]) it runs [`PROBE`] updates on the other, and it moves
//! to that side when it was faster by [`MARGIN`] on the mean time per particle (the mean, not
//! the median: the tail that a busy core makes counts). The first updates compare both. A move
//! is on trial: three updates can be lucky, so after [`RECENT`] updates on the new side their
//! mean is held against the old side's last updates before the probe, and the filter goes back
//! when the new side was the slower after all (otherwise a lucky probe kept it on the slower side
//! until the next probe, up to [`PROBE_EVERY`] updates later).
//!
//! Results do not depend on the choice: every loop gives the same bits on any number of
//! threads, so the choice, which depends on the machine's timing, changes how fast an update
//! is and nothing it returns.

use std::collections::VecDeque;
use std::time::Duration;

use crate::par::Runner;

/// Updates between two probes of the side not in use (100 s at 10 Hz). A probe that finds that
/// side slower costs its updates their extra time: 3 of every 1000 updates, well under the 1 %
/// above the 99th percentile. A slowdown of the side in use is probed at once ([`SLOWDOWN`]);
/// this period bounds how long a side that got faster (a neighbour gone) goes unnoticed.
pub const PROBE_EVERY: u32 = 1000;
/// Updates of a probe (and of each side at the start, after [`WARM_UP`]).
pub const PROBE: usize = 3;
/// Updates at the start not timed: the first builds the model's tables.
pub const WARM_UP: u32 = 2;
/// The side not in use is taken when its mean time per particle is below `1 − MARGIN` of the
/// current side's: a small lead is not worth a move that the next probe may undo.
pub const MARGIN: f64 = 0.05;
/// The current side is probed against the other at once when the median of its last
/// [`TREND`] updates exceeds its time when chosen by this factor (a neighbour took a core, the
/// pauses between scans grew). A median: one slow update alone is no trend.
pub const SLOWDOWN: f64 = 1.25;
/// The updates of the current side whose median is watched.
pub const TREND: usize = 5;
/// The updates of the current side whose mean a probe is compared with.
pub const RECENT: usize = 8;

/// The runner an update takes ([`Mcl::update`](super::Mcl::update)).
#[derive(Debug, Clone)]
pub(crate) enum ThreadPolicy {
    /// `threads: n` (or a machine of one CPU): always this runner.
    Fixed(Runner),
    /// `threads: 0` with a team: chosen update by update.
    Measured(Box<Measured>),
}

/// The state of [`ThreadPolicy::Measured`]. Side 0 is the calling thread alone, side 1 the team.
#[derive(Debug, Clone)]
pub(crate) struct Measured {
    runners: [Runner; 2],
    current: usize,
    /// Recent wall times per particle [s] of each side, newest last (at most [`RECENT`]).
    times: [VecDeque<f64>; 2],
    /// The current side's mean when it was chosen.
    chosen_at: f64,
    /// Updates of a probe still to run on the other side.
    probing: usize,
    /// Updates still to run on the side just moved to before its trial ends (0: none under way).
    trial: usize,
    /// The mean of the old side's last updates before the probe that moved (the trial's bar).
    trial_bar: f64,
    since_probe: u32,
    warm: u32,
    /// The side of the update under way.
    running: usize,
}

impl ThreadPolicy {
    /// The policy of `threads` (0: measured, where the machine has more than one CPU).
    pub(crate) fn new(threads: usize) -> std::io::Result<Self> {
        let runner = Runner::new(threads)?;
        Ok(match (threads, &runner) {
            (0, Runner::Team(_)) => ThreadPolicy::Measured(Box::new(Measured::new(runner))),
            _ => ThreadPolicy::Fixed(runner),
        })
    }

    /// The runner of the next update.
    pub(crate) fn next(&mut self) -> Runner {
        match self {
            ThreadPolicy::Fixed(r) => r.clone(),
            ThreadPolicy::Measured(m) => {
                m.running = if m.probing > 0 { 1 - m.current } else { m.current };
                m.runners[m.running].clone()
            }
        }
    }

    /// The wall time of the update that [`next`](Self::next) ran, over `particles` particles
    /// (updates the gate skipped are not passed: they do not weigh particles).
    pub(crate) fn record(&mut self, wall: Duration, particles: usize) {
        let ThreadPolicy::Measured(m) = self else { return };
        if m.warm < WARM_UP {
            m.warm += 1;
            return;
        }
        let t = wall.as_secs_f64() / particles.max(1) as f64;
        let side = m.running;
        let times = &mut m.times[side];
        if times.len() == RECENT {
            times.pop_front();
        }
        times.push_back(t);
        if m.probing > 0 {
            m.probing -= 1;
            if m.probing == 0 {
                m.decide();
            }
            return;
        }
        if m.chosen_at.is_nan() {
            // The start: PROBE updates of the current side, then a probe of the other.
            if m.times[m.current].len() >= PROBE {
                m.probing = PROBE;
            }
            return;
        }
        m.since_probe += 1;
        if m.trial > 0 {
            m.trial -= 1;
            if m.trial == 0 {
                m.end_trial();
            }
            return;
        }
        let trend = median(m.times[m.current].iter().rev().take(TREND).copied().collect());
        if m.since_probe >= PROBE_EVERY || trend > SLOWDOWN * m.chosen_at {
            m.probing = PROBE;
        }
    }

    /// The side in use: 1 for the calling thread alone, the team's thread count otherwise.
    pub(crate) fn threads_in_use(&self) -> usize {
        let runner = match self {
            ThreadPolicy::Fixed(r) => r,
            ThreadPolicy::Measured(m) => &m.runners[m.current],
        };
        runner.threads()
    }
}

impl Measured {
    /// Starting on the calling thread alone, the other side `team`.
    fn new(team: Runner) -> Self {
        Measured {
            runners: [Runner::Serial, team],
            current: 0,
            times: [VecDeque::new(), VecDeque::new()],
            chosen_at: f64::NAN,
            probing: 0,
            trial: 0,
            trial_bar: f64::NAN,
            since_probe: 0,
            warm: 0,
            running: 0,
        }
    }

    /// After a probe: the other side's probe against the current side's recent updates.
    fn decide(&mut self) {
        let other = 1 - self.current;
        let probe = mean(self.times[other].iter().rev().take(PROBE));
        let here = mean(self.times[self.current].iter());
        if probe < (1.0 - MARGIN) * here {
            self.trial_bar = mean(self.times[self.current].iter().rev().take(PROBE));
            self.trial = RECENT;
            self.current = other;
            self.chosen_at = probe;
        } else {
            self.chosen_at = here;
        }
        self.since_probe = 0;
    }

    /// After [`RECENT`] updates on the side a probe moved to: back to the old side when their
    /// mean is above the old side's last updates before the probe; otherwise that mean is the
    /// side's time from now on (the slowdown's reference).
    fn end_trial(&mut self) {
        let trial = mean(self.times[self.current].iter().rev().take(RECENT));
        if trial > self.trial_bar {
            self.current = 1 - self.current;
            self.chosen_at = self.trial_bar;
        } else {
            self.chosen_at = trial;
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn mean<'a>(v: impl Iterator<Item = &'a f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), &x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measured() -> ThreadPolicy {
        let team = Runner::new(2).expect("two threads");
        ThreadPolicy::Measured(Box::new(Measured::new(team)))
    }

    /// Runs `n` updates whose wall time per particle is `cost(threads)`; the sides taken.
    fn run(p: &mut ThreadPolicy, n: usize, mut cost: impl FnMut(usize) -> f64) -> Vec<usize> {
        (0..n)
            .map(|_| {
                let threads = p.next().threads();
                p.record(Duration::from_secs_f64(cost(threads) * 1000.0), 1000);
                threads
            })
            .collect()
    }

    #[test]
    fn takes_the_faster_side_and_probes_the_other_rarely() {
        // The team twice as fast: after the start it runs every update but the probes.
        let mut p = measured();
        let sides = run(&mut p, 2000, |t| if t > 1 { 1e-6 } else { 2e-6 });
        assert_eq!(p.threads_in_use(), 2);
        let alone = sides[20..].iter().filter(|&&t| t == 1).count();
        assert!(alone <= 2 * 2000 / PROBE_EVERY as usize + PROBE, "{alone} updates alone");
        // One thread faster (a busy core): it moves there, and stays.
        let mut p = measured();
        let sides = run(&mut p, 2000, |t| if t > 1 { 3e-6 } else { 2e-6 });
        assert_eq!(p.threads_in_use(), 1);
        let team = sides[20..].iter().filter(|&&t| t > 1).count();
        assert!(team <= 2 * 2000 / PROBE_EVERY as usize + PROBE, "{team} updates on the team");
    }

    #[test]
    fn a_slowdown_of_the_side_in_use_moves_it_within_a_few_updates() {
        let mut p = measured();
        run(&mut p, 100, |t| if t > 1 { 1e-6 } else { 2e-6 });
        assert_eq!(p.threads_in_use(), 2);
        // A neighbour takes a core: the team now takes three times as long.
        let sides = run(&mut p, 20, |t| if t > 1 { 3e-6 } else { 2e-6 });
        assert_eq!(p.threads_in_use(), 1, "{sides:?}");
        assert!(sides[12..].iter().all(|&t| t == 1), "{sides:?}");
        // One slow update is no trend: no probe.
        let mut p = measured();
        run(&mut p, 100, |t| if t > 1 { 1e-6 } else { 2e-6 });
        let mut k = 0;
        let sides = run(&mut p, 30, |t| {
            k += 1;
            if t > 1 && k == 10 {
                5e-6
            } else if t > 1 {
                1e-6
            } else {
                2e-6
            }
        });
        assert!(sides.iter().all(|&t| t == 2), "{sides:?}");
    }

    #[test]
    fn a_lucky_probe_is_undone_after_its_trial() {
        // One thread 10 % faster, but the team's first probe lucky (its three updates 8 %
        // faster than one thread): it moves to the team, slower from then on by less than the
        // slowdown that triggers a probe, and is back alone after the trial.
        let mut p = measured();
        let mut team_updates = 0;
        let sides = run(&mut p, 300, |t| {
            if t == 1 {
                return 2e-6;
            }
            team_updates += 1;
            if team_updates <= PROBE {
                1.84e-6
            } else {
                2.2e-6
            }
        });
        assert_eq!(p.threads_in_use(), 1, "{sides:?}");
        let team = sides.iter().filter(|&&t| t > 1).count();
        assert!(team <= PROBE + RECENT, "{team} updates on the team: {sides:?}");
        // A move that holds up stays: the team faster from its probe on.
        let mut p = measured();
        let sides = run(&mut p, 300, |t| if t > 1 { 1e-6 } else { 2e-6 });
        assert!(sides[2 + 2 * PROBE..].iter().all(|&t| t == 2), "{sides:?}");
    }

    #[test]
    fn a_fixed_count_is_kept() {
        let mut p = ThreadPolicy::new(1).expect("one thread");
        assert!(run(&mut p, 50, |_| 1e-6).iter().all(|&t| t == 1));
        let mut p = ThreadPolicy::new(3).expect("three threads");
        assert!(run(&mut p, 50, |t| t as f64).iter().all(|&t| t == 3));
    }
}
