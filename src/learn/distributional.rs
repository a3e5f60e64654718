//! The categorical (C51) return distribution: its support and the
//! projection of a shifted, scaled distribution back onto it.

/// `atoms` evenly spaced values on `[v_min, v_max]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Support {
    pub v_min: f32,
    pub v_max: f32,
    pub atoms: Vec<f32>,
}

impl Support {
    pub fn new(v_min: f32, v_max: f32, n: usize) -> Self {
        assert!(
            n >= 2 && v_max > v_min,
            "a support needs two atoms and v_max > v_min"
        );
        let dz = (v_max - v_min) / (n - 1) as f32;
        Support {
            v_min,
            v_max,
            atoms: (0..n).map(|i| v_min + dz * i as f32).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.atoms.len()
    }

    pub fn is_empty(&self) -> bool {
        self.atoms.is_empty()
    }

    pub fn delta(&self) -> f32 {
        (self.v_max - self.v_min) / (self.atoms.len() - 1) as f32
    }

    /// Projects the distribution `probs` over atoms `reward + discount * z`
    /// onto this support, adding into `out` (which must be zeroed).
    ///
    /// Each shifted atom's mass is split between its two neighbours in
    /// proportion to closeness, `max(0, 1 - |Tz - z_i| / dz)` (Dopamine's
    /// form), so a target exactly on an atom keeps all its mass there and
    /// targets beyond the bounds land on the end atoms: no mass is lost.
    pub fn project(&self, reward: f32, discount: f32, probs: &[f32], out: &mut [f32]) {
        let n = self.atoms.len();
        debug_assert_eq!(probs.len(), n);
        debug_assert_eq!(out.len(), n);
        let dz = self.delta();
        for (z, &p) in self.atoms.iter().zip(probs) {
            if p == 0.0 {
                continue;
            }
            let tz = (reward + discount * z).clamp(self.v_min, self.v_max);
            let b = (tz - self.v_min) / dz;
            let lower = (b.floor() as usize).min(n - 1);
            let upper = (lower + 1).min(n - 1);
            let frac = b - lower as f32;
            if upper == lower || frac <= 0.0 {
                out[lower] += p;
            } else {
                out[lower] += p * (1.0 - frac);
                out[upper] += p * frac;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project(s: &Support, r: f32, g: f32, p: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0; s.len()];
        s.project(r, g, p, &mut out);
        out
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
    }

    #[test]
    fn support_is_evenly_spaced() {
        let s = Support::new(-10.0, 10.0, 51);
        assert_eq!(s.atoms[0], -10.0);
        assert!((s.atoms[25]).abs() < 1e-6);
        assert!((s.atoms[50] - 10.0).abs() < 1e-5);
        assert!((s.delta() - 0.4).abs() < 1e-6);
    }

    #[test]
    fn targets_exactly_on_atoms_keep_their_mass() {
        // Atoms -2, -1, 0, 1, 2. Reward 1, discount 1: every atom moves one up,
        // the top one is clamped onto itself.
        let s = Support::new(-2.0, 2.0, 5);
        let p = [0.1, 0.2, 0.3, 0.15, 0.25];
        let out = project(&s, 1.0, 1.0, &p);
        assert!(close(&out, &[0.0, 0.1, 0.2, 0.3, 0.4]), "{out:?}");
        // Identity: reward 0, discount 1.
        assert!(close(&project(&s, 0.0, 1.0, &p), &p));
    }

    #[test]
    fn targets_between_atoms_split_by_distance() {
        // Atom 0 with reward 0.25 -> 0.25: 3/4 to atom 0, 1/4 to atom 1.
        let s = Support::new(-2.0, 2.0, 5);
        let out = project(&s, 0.25, 1.0, &[0.0, 0.0, 1.0, 0.0, 0.0]);
        assert!(close(&out, &[0.0, 0.0, 0.75, 0.25, 0.0]), "{out:?}");
        // Discount 0.5 on atoms -2..2 with reward 0: -1, -0.5, 0, 0.5, 1.
        let out = project(&s, 0.0, 0.5, &[0.2; 5]);
        assert!(close(&out, &[0.0, 0.3, 0.4, 0.3, 0.0]), "{out:?}");
    }

    #[test]
    fn targets_outside_the_support_land_on_the_bounds() {
        let s = Support::new(-2.0, 2.0, 5);
        let p = [0.1, 0.2, 0.3, 0.15, 0.25];
        assert!(close(
            &project(&s, 100.0, 1.0, &p),
            &[0.0, 0.0, 0.0, 0.0, 1.0]
        ));
        assert!(close(
            &project(&s, -100.0, 1.0, &p),
            &[1.0, 0.0, 0.0, 0.0, 0.0]
        ));
        // A terminal transition (discount 0) puts everything at the reward.
        assert!(close(
            &project(&s, -1.0, 0.0, &p),
            &[0.0, 1.0, 0.0, 0.0, 0.0]
        ));
    }

    #[test]
    fn projected_mass_sums_to_one() {
        let s = Support::new(-10.0, 10.0, 51);
        let p: Vec<f32> = (0..51).map(|i| (i as f32 + 1.0) / (51.0 * 26.0)).collect();
        for (r, g) in [
            (0.0, 0.99),
            (0.4, 0.99),
            (-10.0, 0.97),
            (3.7, 0.0),
            (25.0, 0.99),
            (-0.2, 1.0),
        ] {
            let sum: f32 = project(&s, r, g, &p).iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "r {r} g {g}: {sum}");
        }
    }
}
