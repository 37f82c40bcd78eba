//! The contact figures of a run: what each step's state-dependent terms report (drape-integrate's
//! `StepReport::{bounded_steps, smallest_bound, active_set}`), tallied over steps, and the records
//! summary.json makes of a tally (docs/cli.md, "summary.json").
//!
//! One accumulator, [`ContactTally`], serves both records: the whole run's (`summary.contact`) and the
//! steps since the previous frame (`energies[i].contact`). Every frame's tally is kept exactly in
//! `record.bin` ([`ContactTally::WORDS`] words after the energies), so the whole run's tally is the
//! fold of its frames' ([`ContactTally::merge`] is exact: sums of counts, minima and maxima, firsts and
//! lasts). That is how a resumed run recomputes the figures of the part before its checkpoint, and why
//! its summary is the uninterrupted run's.

use drape_forces::ActiveSetStats;
use serde::Serialize;

/// What one step (or one static solve) reports about contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepContact {
    /// Line searches a state-dependent term's step bound (CCD) cut below the full Newton step.
    pub bounded_steps: u64,
    /// The smallest fraction a cut line search started from (`None` when none was cut).
    pub smallest_bound: Option<f64>,
    /// The state-dependent terms' statistics over the step (`None` for a model without contact).
    pub active_set: Option<ActiveSetStats>,
}

/// Contact figures tallied over a run of steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactTally {
    /// Steps counted.
    pub steps: u64,
    /// Collisions active at the end of the last step counted.
    pub active_last: u64,
    /// The sum of the per-step end counts (for the mean).
    pub active_sum: u64,
    /// The most collisions active at any accepted state.
    pub active_max: u64,
    /// The smallest distance between a cloth primitive and an obstacle at any accepted state (m, from
    /// the surface); infinite while no pair came within reach.
    pub min_distance: f64,
    /// Line searches cut by the step bound.
    pub bounded_line_searches: u64,
    /// The smallest fraction a cut line search started from.
    pub smallest_bound: Option<f64>,
    /// The barrier stiffness kappa at the end of the first and the last step counted, and its extremes
    /// over the steps' ends (NaN before a step is counted).
    pub kappa_first: f64,
    pub kappa_last: f64,
    pub kappa_min: f64,
    pub kappa_max: f64,
    /// How many times kappa was raised within the steps (IPC's update).
    pub kappa_raises: u64,
}

impl Default for ContactTally {
    fn default() -> ContactTally {
        ContactTally {
            steps: 0,
            active_last: 0,
            active_sum: 0,
            active_max: 0,
            min_distance: f64::INFINITY,
            bounded_line_searches: 0,
            smallest_bound: None,
            kappa_first: f64::NAN,
            kappa_last: f64::NAN,
            kappa_min: f64::NAN,
            kappa_max: f64::NAN,
            kappa_raises: 0,
        }
    }
}

/// The smaller of two optional fractions.
fn min_option(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// `None` for NaN or an infinity (JSON has neither).
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl ContactTally {
    /// The words of a tally in `record.bin`.
    pub const WORDS: usize = 12;

    /// Counts one step; a step without contact statistics (no state-dependent term) is not counted.
    pub fn add(&mut self, c: &StepContact) {
        let Some(a) = c.active_set else {
            return;
        };
        let one = ContactTally {
            steps: 1,
            active_last: a.active as u64,
            active_sum: a.active as u64,
            active_max: a.max_active as u64,
            min_distance: a.min_distance,
            bounded_line_searches: c.bounded_steps,
            smallest_bound: c.smallest_bound,
            kappa_first: a.stiffness,
            kappa_last: a.stiffness,
            kappa_min: a.stiffness,
            kappa_max: a.stiffness,
            kappa_raises: a.stiffness_updates as u64,
        };
        self.merge(&one);
    }

    /// Appends the steps of `later` (which come after this tally's).
    pub fn merge(&mut self, later: &ContactTally) {
        if later.steps == 0 {
            return;
        }
        if self.steps == 0 {
            *self = *later;
            return;
        }
        self.steps += later.steps;
        self.active_last = later.active_last;
        self.active_sum += later.active_sum;
        self.active_max = self.active_max.max(later.active_max);
        self.min_distance = self.min_distance.min(later.min_distance);
        self.bounded_line_searches += later.bounded_line_searches;
        self.smallest_bound = min_option(self.smallest_bound, later.smallest_bound);
        self.kappa_last = later.kappa_last;
        self.kappa_min = self.kappa_min.min(later.kappa_min);
        self.kappa_max = self.kappa_max.max(later.kappa_max);
        self.kappa_raises += later.kappa_raises;
    }

    /// The whole run's record (`summary.contact`).
    pub fn run_record(&self) -> ContactRecord {
        ContactRecord {
            steps: self.steps,
            active_max: self.active_max,
            active_mean: (self.steps > 0).then(|| self.active_sum as f64 / self.steps as f64),
            min_distance: finite(self.min_distance),
            bounded_line_searches: self.bounded_line_searches,
            smallest_bound: self.smallest_bound,
            kappa_first: finite(self.kappa_first),
            kappa_last: finite(self.kappa_last),
            kappa_min: finite(self.kappa_min),
            kappa_max: finite(self.kappa_max),
            kappa_raises: self.kappa_raises,
        }
    }

    /// The record of the steps since the previous frame (`energies[i].contact`, `static_report.contact`);
    /// `None` when no step was counted (the initial frame).
    pub fn frame_record(&self) -> Option<FrameContact> {
        (self.steps > 0).then(|| FrameContact {
            active: self.active_last,
            active_max: self.active_max,
            min_distance: finite(self.min_distance),
            kappa: self.kappa_last,
            kappa_raises: self.kappa_raises,
            bounded_line_searches: self.bounded_line_searches,
            smallest_bound: self.smallest_bound,
        })
    }

    /// The tally as [`ContactTally::WORDS`] little-endian words (counts as u64, the rest as f64 bits;
    /// a missing smallest bound is NaN).
    pub fn to_words(self) -> [[u8; 8]; ContactTally::WORDS] {
        let u = |v: u64| v.to_le_bytes();
        let f = |v: f64| v.to_le_bytes();
        [
            u(self.steps),
            u(self.active_last),
            u(self.active_sum),
            u(self.active_max),
            f(self.min_distance),
            u(self.bounded_line_searches),
            f(self.smallest_bound.unwrap_or(f64::NAN)),
            f(self.kappa_first),
            f(self.kappa_last),
            f(self.kappa_min),
            f(self.kappa_max),
            u(self.kappa_raises),
        ]
    }

    /// The tally [`ContactTally::to_words`] wrote.
    pub fn from_words(w: &[[u8; 8]; ContactTally::WORDS]) -> ContactTally {
        let u = |k: usize| u64::from_le_bytes(w[k]);
        let f = |k: usize| f64::from_le_bytes(w[k]);
        ContactTally {
            steps: u(0),
            active_last: u(1),
            active_sum: u(2),
            active_max: u(3),
            min_distance: f(4),
            bounded_line_searches: u(5),
            smallest_bound: Some(f(6)).filter(|b| !b.is_nan()),
            kappa_first: f(7),
            kappa_last: f(8),
            kappa_min: f(9),
            kappa_max: f(10),
            kappa_raises: u(11),
        }
    }
}

/// `summary.contact`: the whole run's contact figures (docs/cli.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactRecord {
    /// Steps the figures cover (every step taken; a static solve counts as one).
    pub steps: u64,
    /// The most collisions active at any accepted state of the run.
    pub active_max: u64,
    /// The mean over the steps of the collisions active at each step's end (`null` before a step).
    pub active_mean: Option<f64>,
    /// The smallest cloth-obstacle distance reached (m); `null` if no pair ever came within reach.
    pub min_distance: Option<f64>,
    /// Line searches the CCD step bound cut, over the run.
    pub bounded_line_searches: u64,
    /// The smallest fraction of a Newton step a cut line search started from (`null`: none was cut).
    pub smallest_bound: Option<f64>,
    /// kappa at the end of the first and last steps, and its extremes over the steps' ends.
    pub kappa_first: Option<f64>,
    pub kappa_last: Option<f64>,
    pub kappa_min: Option<f64>,
    pub kappa_max: Option<f64>,
    /// Times kappa was raised within steps, over the run.
    pub kappa_raises: u64,
}

/// The contact figures of one frame (over the steps since the previous frame) or of a static solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameContact {
    /// Collisions active at the frame's state.
    pub active: u64,
    /// The most active at any accepted state since the previous frame.
    pub active_max: u64,
    /// The smallest distance reached since the previous frame (m); `null` if no pair was within reach.
    pub min_distance: Option<f64>,
    /// kappa at the frame's step.
    pub kappa: f64,
    /// Times kappa was raised since the previous frame.
    pub kappa_raises: u64,
    /// Line searches cut by the step bound since the previous frame.
    pub bounded_line_searches: u64,
    /// The smallest fraction they started from.
    pub smallest_bound: Option<f64>,
}

/// `contacts 812, dmin 3.1e-8 m` for a progress bar, from a step's statistics.
pub fn progress_detail(c: &StepContact) -> Option<String> {
    let a = c.active_set?;
    Some(if a.min_distance.is_finite() {
        format!("contacts {}, dmin {:.1e} m", a.active, a.min_distance)
    } else {
        format!("contacts {}", a.active)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(
        active: usize,
        max: usize,
        d: f64,
        kappa: f64,
        raises: usize,
        cut: Option<f64>,
    ) -> StepContact {
        StepContact {
            bounded_steps: u64::from(cut.is_some()),
            smallest_bound: cut,
            active_set: Some(ActiveSetStats {
                active,
                max_active: max,
                min_distance: d,
                stiffness: kappa,
                stiffness_updates: raises,
            }),
        }
    }

    fn steps() -> Vec<StepContact> {
        vec![
            step(0, 0, f64::INFINITY, 10.0, 0, None),
            step(4, 6, 3e-4, 10.0, 0, Some(0.5)),
            step(8, 9, 1e-6, 40.0, 2, Some(0.125)),
            step(7, 8, 2e-6, 20.0, 0, None),
            step(7, 7, 2.5e-6, 20.0, 1, Some(0.25)),
        ]
    }

    #[test]
    fn a_tally_counts_maxima_minima_sums_and_the_first_and_last_kappa() {
        let mut t = ContactTally::default();
        for s in steps() {
            t.add(&s);
        }
        let r = t.run_record();
        assert_eq!(r.steps, 5);
        assert_eq!(r.active_max, 9);
        assert_eq!(r.active_mean, Some(26.0 / 5.0));
        assert_eq!(r.min_distance, Some(1e-6));
        assert_eq!(r.bounded_line_searches, 3);
        assert_eq!(r.smallest_bound, Some(0.125));
        assert_eq!(
            (r.kappa_first, r.kappa_last, r.kappa_min, r.kappa_max),
            (Some(10.0), Some(20.0), Some(10.0), Some(40.0))
        );
        assert_eq!(r.kappa_raises, 3);
        let f = t.frame_record().unwrap();
        assert_eq!((f.active, f.kappa), (7, 20.0));
    }

    #[test]
    fn the_fold_of_frame_tallies_is_the_run_tally_bit_for_bit() {
        let all = steps();
        let mut run = ContactTally::default();
        for s in &all {
            run.add(s);
        }
        // frames after steps 0, 2, 5: windows [], [1, 2], [3, 4, 5]
        let mut folded = ContactTally::default();
        for window in [&all[0..0], &all[0..2], &all[2..5]] {
            let mut w = ContactTally::default();
            for s in window {
                w.add(s);
            }
            let back = ContactTally::from_words(&w.to_words());
            assert_eq!(back.to_words(), w.to_words());
            folded.merge(&back);
        }
        assert_eq!(folded.to_words(), run.to_words());
    }

    #[test]
    fn no_step_and_no_contact_give_nulls_not_numbers() {
        let mut t = ContactTally::default();
        t.add(&StepContact::default());
        assert_eq!(t.steps, 0);
        assert!(t.frame_record().is_none());
        let r = t.run_record();
        assert_eq!(
            (r.active_mean, r.min_distance, r.kappa_first),
            (None, None, None)
        );
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["min_distance"].is_null() && json["kappa_max"].is_null());
        // a step with no pair in reach: the distance is null, kappa a number
        t.add(&step(0, 0, f64::INFINITY, 5.0, 0, None));
        let f = serde_json::to_value(t.frame_record().unwrap()).unwrap();
        assert!(f["min_distance"].is_null());
        assert_eq!(f["kappa"].as_f64(), Some(5.0));
    }

    #[test]
    fn the_progress_detail_names_the_count_and_the_distance() {
        let s = step(812, 900, 3.1e-8, 1.0, 0, None);
        assert_eq!(progress_detail(&s).unwrap(), "contacts 812, dmin 3.1e-8 m");
        assert_eq!(progress_detail(&StepContact::default()), None);
    }
}
