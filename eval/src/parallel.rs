//! The parallel runner every evaluation schedules through: blocks of run
//! indices on the rayon pool, results in index order whatever the number
//! of workers.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::EvalError;

/// The scheduling of every parallel evaluation (the task evaluation,
/// [`crate::task::run_task_all`], and a plant's own lockstep runner),
/// once: runs `0..n` in blocks of at most
/// `max_block` consecutive indices on up to `workers` threads of the current
/// rayon pool (0: as many as the pool has). Each worker builds its state
/// once with `make_worker` (its plants and controller), then takes the next
/// block from a shared counter and runs it with `run_block`, which returns
/// one result per index of the block, in order, until none is left. The
/// results come back in index order, so they depend on `run_block` alone,
/// never on the number of workers or on which worker ran which block.
///
/// Stops at the first error (other workers finish their current block) and
/// returns it.
pub fn par_blocks<W, T, FW, FB>(
    n: usize,
    workers: usize,
    max_block: usize,
    make_worker: FW,
    run_block: FB,
) -> Result<Vec<T>, EvalError>
where
    T: Send,
    FW: Fn() -> Result<W, EvalError> + Sync,
    FB: Fn(&mut W, std::ops::Range<usize>) -> Result<Vec<T>, EvalError> + Sync,
{
    if n == 0 {
        return Ok(Vec::new());
    }
    let pool = rayon::current_num_threads().max(1);
    let workers = if workers == 0 { pool } else { workers }.min(n).max(1);
    // Blocks small enough that every worker gets work, at most `max_block`.
    let block = n.div_ceil(workers).clamp(1, max_block.max(1));
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    // Per worker: its blocks as (first index, results).
    type Blocks<T> = Vec<(usize, Vec<T>)>;
    let per_worker: Vec<Result<Blocks<T>, EvalError>> = (0..workers)
        .into_par_iter()
        .map(|_| {
            // Nothing left (a late worker): do not build a plant for nothing.
            if next.load(Ordering::Relaxed) >= n || failed.load(Ordering::Relaxed) {
                return Ok(Vec::new());
            }
            let work = || -> Result<Blocks<T>, EvalError> {
                let mut state = make_worker()?;
                let mut out = Vec::new();
                loop {
                    if failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let from = next.fetch_add(block, Ordering::Relaxed);
                    if from >= n {
                        break;
                    }
                    let to = (from + block).min(n);
                    rsddpg_harness::breadcrumb::at(|| format!("runs {from}..{to} of {n}"));
                    let results = run_block(&mut state, from..to)?;
                    if results.len() != to - from {
                        return Err(EvalError::Invalid(format!(
                            "internal: a block of {} runs gave {} results",
                            to - from,
                            results.len()
                        )));
                    }
                    out.push((from, results));
                }
                Ok(out)
            };
            let r = work();
            if r.is_err() {
                failed.store(true, Ordering::Relaxed);
            }
            r
        })
        .collect();
    let mut blocks = Vec::new();
    for r in per_worker {
        blocks.extend(r?);
    }
    blocks.sort_by_key(|(from, _)| *from);
    let all: Vec<T> = blocks.into_iter().flat_map(|(_, b)| b).collect();
    if all.len() != n {
        return Err(EvalError::Invalid(format!(
            "internal: {} of {n} runs finished",
            all.len()
        )));
    }
    Ok(all)
}
