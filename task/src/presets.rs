//! The preset names of SPEC §3 as data, for the crates that must not
//! depend on the trainer (eval, the report). The trainer's `Preset` enum is
//! checked against [`PRESETS`] in its tests.

/// The selected-policy preset: the paper's system.
pub const RS_DDPG: &str = "rs-ddpg";

/// Every preset, in the SPEC's order (= the trainer's `Preset::ALL`).
pub const PRESETS: [&str; 8] = [
    "rs-ddpg",
    "ddpg",
    "td3",
    "rs-ddpg-no-delay",
    "rs-ddpg-no-exp",
    "rs-ddpg-no-curriculum",
    "td3-exp",
    "rs-ddpg-residual",
];

/// Fig 1: rs-ddpg against the baselines (and td3-exp, which separates the
/// reward from the algorithm).
pub const ALGORITHMS: [&str; 4] = ["rs-ddpg", "ddpg", "td3", "td3-exp"];

/// The ablations of rs-ddpg (Fig 2, beside rs-ddpg itself).
pub const ABLATIONS: [&str; 3] = [
    "rs-ddpg-no-delay",
    "rs-ddpg-no-exp",
    "rs-ddpg-no-curriculum",
];

/// The order of presets in tables: [`ALGORITHMS`], then [`ABLATIONS`],
/// then the rest of [`PRESETS`] in SPEC order.
pub fn table_order() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = ALGORITHMS.iter().chain(&ABLATIONS).copied().collect();
    for p in PRESETS {
        if !v.contains(&p) {
            v.push(p);
        }
    }
    v
}

/// Whether `name` is a preset.
pub fn is_preset(name: &str) -> bool {
    PRESETS.contains(&name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_name_presets_and_the_table_order_lists_each_once() {
        assert!(ALGORITHMS.iter().chain(&ABLATIONS).all(|p| is_preset(p)));
        assert!(is_preset(RS_DDPG));
        let o = table_order();
        assert_eq!(o.len(), PRESETS.len());
        assert!(PRESETS.iter().all(|p| o.contains(p)));
        assert_eq!(
            o[..7],
            [
                "rs-ddpg",
                "ddpg",
                "td3",
                "td3-exp",
                "rs-ddpg-no-delay",
                "rs-ddpg-no-exp",
                "rs-ddpg-no-curriculum"
            ]
        );
    }
}
