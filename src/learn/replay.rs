//! Experience replay: a ring buffer of n-step transitions, sampled
//! uniformly or in proportion to priority (Schaul et al. 2016).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// One stored transition: `reward` is the discounted n-step return and
/// `discount` the factor on the bootstrap value at `next_obs` (gamma^k, or 0
/// when the episode terminated inside the k steps; a truncation still
/// bootstraps). Under a switching cost `reward` has the commitment rewards
/// of the steps after the first added, and `running` is the behaviour still
/// running at `next_obs` (none where it ended for a reason of its own):
/// the bootstrap earns the cost only by keeping it.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub obs: Vec<f32>,
    pub action: usize,
    pub reward: f32,
    pub discount: f32,
    pub next_obs: Vec<f32>,
    pub running: Option<usize>,
}

/// One environment step, as the n-step window takes it.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    pub obs: &'a [f32],
    pub action: usize,
    pub reward: f32,
    /// What this step earned for commitment: the switching cost for keeping
    /// the running behaviour (or for any action once it ended for a reason
    /// of its own), 0 for leaving it or without a switching cost. Paid as a
    /// bonus for staying rather than a charge for leaving, so that ending
    /// the episode never saves costs to come.
    pub commit: f32,
    pub next_obs: &'a [f32],
    /// The behaviour running at `next_obs`, that switching away from costs:
    /// none without a switching cost, or where the behaviour ended.
    pub running: Option<usize>,
    pub end: StepEnd,
}

/// How a step left the episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepEnd {
    Continues,
    /// A terminal state: nothing to bootstrap from.
    Terminated,
    /// Cut by a time limit: the next state still has a value.
    Truncated,
}

impl StepEnd {
    pub fn of(terminated: bool, truncated: bool) -> Self {
        match (terminated, truncated) {
            (true, _) => StepEnd::Terminated,
            (false, true) => StepEnd::Truncated,
            _ => StepEnd::Continues,
        }
    }
}

/// Turns single steps into n-step transitions.
#[derive(Clone, Debug)]
pub struct NStep {
    n: usize,
    gamma: f32,
    /// Observation, action, reward and commitment reward of each step.
    pending: VecDeque<(Vec<f32>, usize, f32, f32)>,
}

impl NStep {
    pub fn new(n: usize, gamma: f32) -> Self {
        assert!(n >= 1);
        NStep {
            n,
            gamma,
            pending: VecDeque::with_capacity(n),
        }
    }

    /// Adds one step; returns the transitions it completes (one when the
    /// window is full, all pending ones when the episode ended).
    pub fn push(&mut self, step: Step<'_>, out: &mut Vec<Transition>) {
        self.pending
            .push_back((step.obs.to_vec(), step.action, step.reward, step.commit));
        let terminated = step.end == StepEnd::Terminated;
        let ended = step.end != StepEnd::Continues;
        if !ended && self.pending.len() < self.n {
            return;
        }
        loop {
            let k = self.pending.len();
            let mut ret = 0.0;
            let mut g = 1.0;
            for (_, _, r, commit) in &self.pending {
                ret += g * (r + commit);
                g *= self.gamma;
            }
            let (o, a, _, first) = self.pending.pop_front().expect("non-empty");
            // The first step's own commitment is the decision's, not the
            // value's: its state does not say what ran before (see
            // `ValueLearner`).
            ret -= first;
            out.push(Transition {
                obs: o,
                action: a,
                reward: ret,
                discount: if terminated {
                    0.0
                } else {
                    self.gamma.powi(k as i32)
                },
                next_obs: step.next_obs.to_vec(),
                running: if terminated { None } else { step.running },
            });
            if !ended || self.pending.is_empty() {
                break;
            }
        }
    }
}

/// A sampled batch, flat and row-major.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub obs: Vec<f32>,
    pub actions: Vec<usize>,
    pub rewards: Vec<f32>,
    pub discounts: Vec<f32>,
    pub next_obs: Vec<f32>,
    pub running: Vec<Option<usize>>,
    /// Importance-sampling weights (all 1 for uniform replay).
    pub weights: Vec<f32>,
    /// Buffer slots, to update priorities.
    pub indices: Vec<usize>,
}

impl Batch {
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

/// A sum tree over leaf priorities: O(log n) update and prefix-sum search.
#[derive(Clone, Debug)]
pub struct SumTree {
    leaves: usize,
    nodes: Vec<f64>,
}

impl SumTree {
    pub fn new(capacity: usize) -> Self {
        let leaves = capacity.next_power_of_two();
        SumTree {
            leaves,
            nodes: vec![0.0; 2 * leaves],
        }
    }

    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    pub fn get(&self, i: usize) -> f64 {
        self.nodes[self.leaves + i]
    }

    pub fn set(&mut self, i: usize, value: f64) {
        let mut node = self.leaves + i;
        self.nodes[node] = value;
        while node > 1 {
            node /= 2;
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// The leaf where the running sum of priorities passes `mass`
    /// (`0 <= mass < total`), never a leaf of priority 0.
    pub fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.leaves {
            let left = 2 * node;
            if mass < self.nodes[left] || self.nodes[left + 1] <= 0.0 {
                node = left;
            } else {
                mass -= self.nodes[left];
                node = left + 1;
            }
        }
        node - self.leaves
    }
}

/// How transitions are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    Uniform,
    /// Priority `p^alpha`, importance weights `(N P(i))^-beta / max`.
    Prioritized {
        alpha: f64,
        eps: f64,
    },
}

/// A fixed-capacity ring buffer of transitions.
#[derive(Clone, Debug)]
pub struct Replay {
    dim: usize,
    capacity: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    discounts: Vec<f32>,
    running: Vec<Option<usize>>,
    sampling: Sampling,
    tree: Option<SumTree>,
    max_priority: f64,
}

impl Replay {
    pub fn new(capacity: usize, dim: usize, sampling: Sampling) -> Self {
        assert!(capacity >= 1);
        Replay {
            dim,
            capacity,
            len: 0,
            next: 0,
            obs: vec![0.0; capacity * dim],
            next_obs: vec![0.0; capacity * dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            discounts: vec![0.0; capacity],
            running: vec![None; capacity],
            tree: matches!(sampling, Sampling::Prioritized { .. }).then(|| SumTree::new(capacity)),
            sampling,
            max_priority: 1.0,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores a transition, overwriting the oldest when full. New
    /// transitions get the largest priority seen, so each is replayed soon.
    pub fn push(&mut self, t: &Transition) {
        let i = self.next;
        let d = self.dim;
        self.obs[i * d..(i + 1) * d].copy_from_slice(&t.obs);
        self.next_obs[i * d..(i + 1) * d].copy_from_slice(&t.next_obs);
        self.actions[i] = t.action;
        self.rewards[i] = t.reward;
        self.discounts[i] = t.discount;
        self.running[i] = t.running;
        if let (Some(tree), Sampling::Prioritized { alpha, .. }) = (&mut self.tree, self.sampling) {
            tree.set(i, self.max_priority.powf(alpha));
        }
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draws `n` transitions into `out`; `beta` is the importance-sampling
    /// exponent (ignored for uniform replay).
    pub fn sample(&self, n: usize, beta: f64, rng: &mut ChaCha8Rng, out: &mut Batch) {
        assert!(self.len > 0, "sampling an empty replay buffer");
        out.indices.clear();
        out.weights.clear();
        match &self.tree {
            None => {
                for _ in 0..n {
                    out.indices.push(rng.random_range(0..self.len));
                    out.weights.push(1.0);
                }
            }
            Some(tree) => {
                // Stratified: one draw from each of n equal slices of the mass.
                let total = tree.total();
                let slice = total / n as f64;
                let mut max_w = 0.0f64;
                for k in 0..n {
                    let mass =
                        (slice * (k as f64 + rng.random::<f64>())).min(total * (1.0 - 1e-12));
                    let i = tree.find(mass).min(self.len - 1);
                    let p = tree.get(i) / total;
                    let w = (self.len as f64 * p).powf(-beta);
                    max_w = max_w.max(w);
                    out.indices.push(i);
                    out.weights.push(w as f32);
                }
                for w in &mut out.weights {
                    *w = (f64::from(*w) / max_w) as f32;
                }
            }
        }
        let d = self.dim;
        out.obs.clear();
        out.next_obs.clear();
        out.actions.clear();
        out.rewards.clear();
        out.discounts.clear();
        out.running.clear();
        for &i in &out.indices {
            out.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            out.actions.push(self.actions[i]);
            out.rewards.push(self.rewards[i]);
            out.discounts.push(self.discounts[i]);
            out.running.push(self.running[i]);
        }
    }

    /// Sets the priorities of sampled slots from their new errors.
    pub fn update_priorities(&mut self, indices: &[usize], errors: &[f32]) {
        let (Some(tree), Sampling::Prioritized { alpha, eps }) = (&mut self.tree, self.sampling)
        else {
            return;
        };
        for (&i, &e) in indices.iter().zip(errors) {
            let p = f64::from(e.abs()) + eps;
            self.max_priority = self.max_priority.max(p);
            tree.set(i, p.powf(alpha));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn sum_tree_sums_and_finds() {
        let mut t = SumTree::new(5);
        for (i, p) in [1.0, 0.0, 3.0, 2.0, 4.0].into_iter().enumerate() {
            t.set(i, p);
        }
        assert_eq!(t.total(), 10.0);
        // Prefix sums: [0,1) -> 0, [1,4) -> 2, [4,6) -> 3, [6,10) -> 4.
        assert_eq!(t.find(0.0), 0);
        assert_eq!(t.find(0.999), 0);
        assert_eq!(t.find(1.0), 2);
        assert_eq!(t.find(3.99), 2);
        assert_eq!(t.find(4.0), 3);
        assert_eq!(t.find(5.5), 3);
        assert_eq!(t.find(6.0), 4);
        assert_eq!(t.find(9.99), 4);
        t.set(2, 0.5);
        assert_eq!(t.total(), 7.5);
        assert_eq!(t.find(1.2), 2);
        assert_eq!(t.find(1.6), 3);
    }

    /// A step without a switching cost.
    fn step<'a>(
        obs: &'a [f32],
        action: usize,
        reward: f32,
        next: &'a [f32],
        end: StepEnd,
    ) -> Step<'a> {
        Step {
            obs,
            action,
            reward,
            commit: 0.0,
            next_obs: next,
            running: None,
            end,
        }
    }

    #[test]
    fn n_step_returns_discount_and_flush() {
        let mut ns = NStep::new(3, 0.5);
        let mut out = Vec::new();
        let o: Vec<Vec<f32>> = (0..8).map(|x| vec![x as f32]).collect();
        ns.push(step(&o[0], 0, 1.0, &o[1], StepEnd::Continues), &mut out);
        ns.push(step(&o[1], 1, 2.0, &o[2], StepEnd::Continues), &mut out);
        assert!(out.is_empty());
        ns.push(step(&o[2], 2, 4.0, &o[3], StepEnd::Continues), &mut out);
        // 1 + 0.5 * 2 + 0.25 * 4 = 3, bootstrap 0.5^3 from obs 3.
        assert_eq!(
            out,
            vec![Transition {
                obs: o[0].clone(),
                action: 0,
                reward: 3.0,
                discount: 0.125,
                next_obs: o[3].clone(),
                running: None,
            }]
        );
        out.clear();
        // Termination flushes the window: 2 + 0.5*4 + 0.25*8, 4 + 0.5*8, 8.
        ns.push(step(&o[3], 3, 8.0, &o[4], StepEnd::Terminated), &mut out);
        let rewards: Vec<f32> = out.iter().map(|t| t.reward).collect();
        assert_eq!(rewards, vec![6.0, 8.0, 8.0]);
        assert!(out.iter().all(|t| t.discount == 0.0 && t.next_obs == o[4]));
        out.clear();
        // Truncation flushes too, but still bootstraps.
        ns.push(step(&o[5], 5, 1.0, &o[6], StepEnd::Continues), &mut out);
        ns.push(step(&o[6], 6, 1.0, &o[7], StepEnd::Truncated), &mut out);
        let got: Vec<(f32, f32)> = out.iter().map(|t| (t.reward, t.discount)).collect();
        assert_eq!(got, vec![(1.5, 0.25), (1.0, 0.5)]);
    }

    #[test]
    fn commitment_rewards_after_the_first_step_add_to_the_return() {
        let mut ns = NStep::new(2, 0.5);
        let mut out = Vec::new();
        let o = [vec![0.0], vec![1.0], vec![2.0], vec![3.0]];
        let step = |i: usize, action, commit, running| Step {
            obs: &o[i],
            action,
            reward: 1.0,
            commit,
            next_obs: &o[i + 1],
            running,
            end: StepEnd::Continues,
        };
        // A switch into action 1 (what it earned stays with the decision),
        // a switch into 2 that earns nothing, then 2 kept, earning 0.25.
        ns.push(step(0, 1, 0.0, Some(1)), &mut out);
        ns.push(step(1, 2, 0.0, Some(2)), &mut out);
        ns.push(step(2, 2, 0.25, Some(2)), &mut out);
        let got: Vec<(f32, Option<usize>)> = out.iter().map(|t| (t.reward, t.running)).collect();
        // 1 + 0.5 * 1 and 1 + 0.5 * (1 + 0.25); each leaves 2 running.
        assert_eq!(got, vec![(1.5, Some(2)), (1.625, Some(2))]);
        out.clear();
        // A terminal state has nothing running to keep.
        ns.push(
            Step {
                end: StepEnd::Terminated,
                ..step(2, 2, 0.25, Some(2))
            },
            &mut out,
        );
        assert!(out.iter().all(|t| t.running.is_none()));
    }

    #[test]
    fn prioritized_sampling_follows_priorities_and_weights_correct_it() {
        let mut r = Replay::new(
            4,
            1,
            Sampling::Prioritized {
                alpha: 1.0,
                eps: 0.0,
            },
        );
        for i in 0..4 {
            r.push(&Transition {
                obs: vec![i as f32],
                action: i,
                reward: 0.0,
                discount: 0.0,
                next_obs: vec![0.0],
                running: None,
            });
        }
        r.update_priorities(&[0, 1, 2, 3], &[1.0, 1.0, 1.0, 5.0]);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut b = Batch::default();
        let mut count = [0usize; 4];
        for _ in 0..1000 {
            r.sample(8, 1.0, &mut rng, &mut b);
            for &i in &b.indices {
                count[i] += 1;
            }
        }
        // P = 1/8, 1/8, 1/8, 5/8 of 8000 draws.
        assert!((4500..5500).contains(&count[3]), "{count:?}");
        assert!(
            count[..3].iter().all(|&c| (800..1200).contains(&c)),
            "{count:?}"
        );
        // With beta 1 the weights undo the bias: w = 1/(N P) / max.
        r.sample(8, 1.0, &mut rng, &mut b);
        for (&i, &w) in b.indices.iter().zip(&b.weights) {
            let want = if i == 3 { 0.2 } else { 1.0 };
            assert!((w - want).abs() < 1e-6, "slot {i}: {w}");
        }
    }

    #[test]
    fn the_ring_overwrites_the_oldest() {
        let mut r = Replay::new(2, 1, Sampling::Uniform);
        for i in 0..3 {
            r.push(&Transition {
                obs: vec![i as f32],
                action: i,
                reward: 0.0,
                discount: 1.0,
                next_obs: vec![0.0],
                running: None,
            });
        }
        assert_eq!(r.len(), 2);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut b = Batch::default();
        r.sample(50, 0.0, &mut rng, &mut b);
        assert!(b.actions.iter().all(|&a| a == 1 || a == 2));
    }
}
