//! A co-simulation master's exchange delay between a plant and its
//! controller, defined once: `rsddpg simulate --controller-delay` and the
//! evaluation's `EpisodeOptions::controller_delay` both run the law through
//! a [`DelayLine`], so they cannot disagree about which sample the law sees.
//!
//! With a delay of n communication steps, call k receives y_k and the
//! command held on [t_k, t_k+1) is u_k = law(y_(k−n)). Before n samples
//! exist the [`DelayFill`] says what is sent: law(y_0) (a master that
//! exchanges the initial values in initialization mode, as OSP libcosim),
//! or the start values, u = 0, with the law first reading zero inputs (fmpy's
//! `simulate_ssp`, whose connections all start at 0.0). n = 1 is what a
//! Jacobi master adds to a direct-feedthrough controller FMU.
//!
//! A controller with state (a policy's action history) advances once per
//! step from k = n on ([`Exchange::Act`]), as the controller FMU does in a
//! Jacobi master (one `fmi2DoStep` per step); the `initial` fill's commands
//! before are reads of its outputs without a step ([`Exchange::Peek`]:
//! `Controller::peek`, the state left alone).
//!
//! The line holds one row per call of any width, so a batch of plants
//! stepped in lockstep (all at the same k) shares one line: each plant's
//! part of the row is delayed exactly as it would be alone.

use std::collections::VecDeque;

/// What a delayed controller sends before n samples exist.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DelayFill {
    /// u_k = law(y_0) for k < n.
    #[default]
    Initial,
    /// u_k = 0 for k < n, and the law's first input (at k = n) reads as
    /// zeros instead of y_0.
    Zero,
}

impl DelayFill {
    /// The command-line word (`initial`, `zero`).
    pub fn name(self) -> &'static str {
        match self {
            DelayFill::Initial => "initial",
            DelayFill::Zero => "zero",
        }
    }
}

/// What to send at one exchange ([`DelayLine::exchange`]).
#[derive(Debug, PartialEq)]
pub enum Exchange<'a> {
    /// Send u = 0 without calling the law.
    Zero,
    /// Send law(this input), read without advancing the controller's state
    /// (the `initial` fill).
    Peek(&'a [f64]),
    /// Send law(this input), the controller acting (its state advances).
    Act(&'a [f64]),
}

impl<'a> Exchange<'a> {
    /// The law's input, when the law is called.
    pub fn input(&self) -> Option<&'a [f64]> {
        match *self {
            Exchange::Zero => None,
            Exchange::Peek(y) | Exchange::Act(y) => Some(y),
        }
    }
}

/// The last n + 1 inputs of a law delayed by n calls (see the module doc).
#[derive(Debug, Clone)]
pub struct DelayLine {
    n: usize,
    fill: DelayFill,
    /// y_(k−n) … y_k (at most n + 1 rows), oldest first.
    rows: VecDeque<Vec<f64>>,
    /// The zero input of the first law call under [`DelayFill::Zero`].
    zeros: Vec<f64>,
    k: usize,
}

impl DelayLine {
    /// A line delaying by `n` calls, empty.
    pub fn new(n: usize, fill: DelayFill) -> Self {
        Self {
            n,
            fill,
            rows: VecDeque::with_capacity(n + 1),
            zeros: Vec::new(),
            k: 0,
        }
    }

    /// The delay, in calls (communication steps).
    pub fn delay(&self) -> usize {
        self.n
    }

    /// Empties the line for a new run (call 0 comes next).
    pub fn reset(&mut self) {
        self.rows.clear();
        self.k = 0;
    }

    /// Call k: takes y_k and says what the command u_k is. Rows are reused
    /// once the line is full (no allocation after the first n + 1 calls of
    /// a width).
    pub fn exchange(&mut self, y: &[f64]) -> Exchange<'_> {
        let k = self.k;
        self.k += 1;
        let mut row = if self.rows.len() == self.n + 1 {
            self.rows.pop_front().expect("a full line")
        } else {
            Vec::with_capacity(y.len())
        };
        row.clear();
        row.extend_from_slice(y);
        self.rows.push_back(row);
        match (k < self.n, self.fill) {
            // rows[0] is y_0 while k < n, and y_(k−n) after.
            (true, DelayFill::Zero) => Exchange::Zero,
            (true, DelayFill::Initial) => Exchange::Peek(&self.rows[0]),
            (false, DelayFill::Zero) if k == self.n && self.n > 0 => {
                self.zeros.clear();
                self.zeros.resize(y.len(), 0.0);
                Exchange::Act(&self.zeros)
            }
            (false, _) => Exchange::Act(&self.rows[0]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// law(y) = 10·y + 1 (so law(0) ≠ 0 shows where zeros were read).
    fn run(n: usize, fill: DelayFill) -> Vec<f64> {
        let mut line = DelayLine::new(n, fill);
        (0..5)
            .map(|k| match line.exchange(&[k as f64 + 1.0]).input() {
                None => 0.0,
                Some(y) => 10.0 * y[0] + 1.0,
            })
            .collect()
    }

    #[test]
    fn delayed_law_reproduces_the_masters_exchanges() {
        // y_k = k + 1.
        assert_eq!(run(0, DelayFill::Initial), [11.0, 21.0, 31.0, 41.0, 51.0]);
        // libcosim: u_0 = law(y_0), u_k = law(y_(k-1)).
        assert_eq!(run(1, DelayFill::Initial), [11.0, 11.0, 21.0, 31.0, 41.0]);
        // fmpy simulate_ssp: u_0 = 0, u_1 = law(0), u_k = law(y_(k-1)).
        assert_eq!(run(1, DelayFill::Zero), [0.0, 1.0, 21.0, 31.0, 41.0]);
        assert_eq!(run(2, DelayFill::Initial), [11.0, 11.0, 11.0, 21.0, 31.0]);
        assert_eq!(run(2, DelayFill::Zero), [0.0, 0.0, 1.0, 21.0, 31.0]);
    }

    #[test]
    fn the_initial_fill_peeks_and_every_later_step_acts_once() {
        let mut line = DelayLine::new(2, DelayFill::Initial);
        assert!(matches!(line.exchange(&[1.0]), Exchange::Peek([1.0])));
        assert!(matches!(line.exchange(&[2.0]), Exchange::Peek([1.0])));
        assert!(matches!(line.exchange(&[3.0]), Exchange::Act([1.0])));
        assert!(matches!(line.exchange(&[4.0]), Exchange::Act([2.0])));
        let mut line = DelayLine::new(1, DelayFill::Zero);
        assert_eq!(line.exchange(&[1.0]), Exchange::Zero);
        assert!(matches!(line.exchange(&[2.0]), Exchange::Act([0.0])));
        assert!(matches!(line.exchange(&[3.0]), Exchange::Act([2.0])));
        let mut line = DelayLine::new(0, DelayFill::Zero);
        assert!(matches!(line.exchange(&[1.0]), Exchange::Act([1.0])));
    }

    #[test]
    fn a_reset_line_starts_again_and_a_row_of_lanes_is_delayed_per_lane() {
        let mut line = DelayLine::new(1, DelayFill::Initial);
        let _ = line.exchange(&[5.0, 50.0]);
        let _ = line.exchange(&[6.0, 60.0]);
        line.reset();
        assert_eq!(line.exchange(&[1.0, 10.0]), Exchange::Peek(&[1.0, 10.0]));
        assert_eq!(line.exchange(&[2.0, 20.0]), Exchange::Act(&[1.0, 10.0]));
        assert_eq!(line.exchange(&[3.0, 30.0]), Exchange::Act(&[2.0, 20.0]));
    }
}
