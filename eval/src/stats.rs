//! Order statistics and means over runs and seeds: the task crate's
//! ([`rsddpg_task::stats`], their one home), re-exported where eval's
//! modules and users have always found them.
//!
//! A settling time that never happened (`None`) enters the statistics as +∞,
//! so a median of ∞ says "more than half the runs never settled"; it is
//! written to JSON as `null` and to tables as "—" or "∞".

pub use rsddpg_task::stats::{
    finite, mean, median, median_sorted, percentile_sorted, settling_values, sorted, std_dev,
};
