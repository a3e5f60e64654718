//! What calm costs at least: the sawtooth estimate of the frontier
//! (docs/decisions/0033). A need served in behaviours that start `f` times a
//! step drifts away between them and is brought back while its action runs:
//! its deficit is a sawtooth from 0 to `A = v (1 - v/e) / f` (drift `v`,
//! the action's expected effect `e`), and its weighted mean is what those
//! behaviours cost. With `R` behaviour starts a step shared among the needs
//! as well as possible, the sum of the sawtooth means is what a switching
//! rate costs physiological well-being in a world relaxed to help: the user
//! always there, the light dark when sleep is due, no agenda, no energy
//! spent by the serving actions. It is an estimate, not a proof: the real
//! world's constraints sit on top of it, and they may overlap it.

use crate::model::{ModelConfig, Process, Weighting};

/// One need: how fast it drifts and how much of the time its action must run.
struct Need {
    /// The sawtooth's rise per behaviour start a step: `v (1 - v/e)`.
    rise: f64,
    ideal: f64,
}

/// The sawtooth's mean weighted deficit, for one need rising `amplitude`.
fn mean_cost(need: &Need, amplitude: f64, weighting: Weighting) -> f64 {
    let a = amplitude;
    match (weighting, need.ideal >= 50.0) {
        (Weighting::Uniform, _) => a / 2.0,
        // w = cv / 100 = 1 - d / 100 below an ideal of 100 ...
        (Weighting::CurrentValue, true) => a / 2.0 - a * a / 300.0,
        // ... and d / 100 above an ideal of 0.
        (Weighting::CurrentValue, false) => a * a / 300.0,
    }
}

fn needs(config: &ModelConfig) -> Vec<Need> {
    Process::ALL
        .iter()
        .filter_map(|&p| {
            let process = config.processes.get(p);
            let v = process.variation.abs();
            let toward = -process.variation.signum();
            // The action that serves it best, at its expected effect.
            let e = crate::model::Action::ALL
                .iter()
                .map(|&a| {
                    let action = config.actions.get(a);
                    action.effects.get(&p).copied().unwrap_or(0.0) * toward * action.success_chance
                })
                .fold(0.0, f64::max);
            (v > 0.0 && e > v).then(|| Need {
                rise: v * (1.0 - v / e),
                ideal: process.ideal,
            })
        })
        .collect()
}

/// Behaviour starts are shared out from the share that keeps each need
/// under this deficit (the literal weighting makes deficits near death
/// weigh less, so a cost taken further would fall where it should rise).
const START_BELOW: f64 = 50.0;

/// The least sum of the needs' mean weighted deficits at `changes_per_minute`
/// behaviour starts, shared among the needs one thousandth at a time to the
/// need it helps most (the costs are convex in the share, so this is the
/// best split); infinite where the rate cannot keep every need under
/// [`START_BELOW`].
pub fn sawtooth_cost(config: &ModelConfig, changes_per_minute: f64) -> f64 {
    let needs = needs(config);
    let starts = changes_per_minute * config.step_seconds / 60.0;
    let weighting = config.reward.wellbeing_weighting;
    let mut share: Vec<f64> = needs.iter().map(|n| n.rise / START_BELOW).collect();
    let left = starts - share.iter().sum::<f64>();
    if left < 0.0 {
        return f64::INFINITY;
    }
    let quantum = left / 1000.0;
    let cost = |n: &Need, f: f64| mean_cost(n, n.rise / f, weighting);
    for _ in 0..1000 {
        let gain = |i: usize| cost(&needs[i], share[i]) - cost(&needs[i], share[i] + quantum);
        let best = (0..needs.len())
            .max_by(|&a, &b| gain(a).total_cmp(&gain(b)))
            .expect("the model has needs");
        share[best] += quantum;
    }
    needs.iter().zip(&share).map(|(n, &f)| cost(n, f)).sum()
}

/// Physiological well-being at `changes_per_minute`, estimated from a
/// measured `(changes_per_minute, well-being)`: the measured value less what
/// the sawtooth adds between the two rates.
pub fn estimate(config: &ModelConfig, from: (f64, f64), changes_per_minute: f64) -> f64 {
    let n = Process::ALL.len() as f64;
    from.1 - (sawtooth_cost(config, changes_per_minute) - sawtooth_cost(config, from.0)) / n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calm_costs_more_the_fewer_the_changes_and_halving_them_about_doubles_it() {
        let config = ModelConfig::default();
        let at = |cpm| sawtooth_cost(&config, cpm);
        assert!(at(110.0) < at(55.0) && at(55.0) < at(20.0) && at(20.0) < at(10.0));
        // Mostly A / 2 = rise / 2f: the cost goes as 1 / rate.
        let ratio = at(20.0) / at(40.0);
        assert!((1.8..2.05).contains(&ratio), "{ratio}");
        // From a measured point the estimate starts there and falls.
        assert_eq!(estimate(&config, (110.0, 97.4), 110.0), 97.4);
        assert!(estimate(&config, (110.0, 97.4), 20.0) < 97.0);
    }
}
