//! Hill-type muscles: pure functions of activation, length and lengthening speed (eq. 1),
//! and the antagonist pair that turns two motor neurons into one joint torque.

use crate::config::MuscleConfig;

/// The constants of eq. 1 shared by every muscle, with `A_sh` derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillMuscle {
    /// Passive shape factor K_sh.
    pub k_sh: f64,
    /// Resting length R_L.
    pub rest_length: f64,
    /// Maximum length L_max.
    pub max_length: f64,
    /// Shortest length, reached at one end of the joint's range.
    pub min_length: f64,
    /// Viscosity b.
    pub viscosity: f64,
    /// A_sh = R_L^2 / (L_max - R_L)^2 (paper: 4.34 for 2.5 and 3.7).
    pub a_sh: f64,
    /// exp(K_sh) - 1, the normaliser of T_P.
    exp_k_minus_1: f64,
}

impl HillMuscle {
    /// Builds the muscle from the config's constants.
    pub fn new(c: &MuscleConfig) -> Self {
        let span = c.max_length - c.rest_length;
        Self {
            k_sh: c.k_sh,
            rest_length: c.rest_length,
            max_length: c.max_length,
            min_length: c.min_length,
            viscosity: c.viscosity,
            a_sh: c.rest_length * c.rest_length / (span * span),
            exp_k_minus_1: c.k_sh.exp_m1(),
        }
    }

    /// Active force T_A (eq. 1) for activation `a` in [0, 1] and length `x`.
    #[inline]
    pub fn active(&self, a: f64, t_max: f64, x: f64) -> f64 {
        let d = x - self.rest_length;
        // eq. 1, T_A = a (T_max - A_sh T_max (x - R_L)^2 / R_L^2)
        a * (t_max - self.a_sh * t_max * d * d / (self.rest_length * self.rest_length))
    }

    /// Passive elastic force T_P (eq. 1).
    #[inline]
    pub fn passive(&self, t_max: f64, x: f64) -> f64 {
        let s = (x - self.rest_length) / (self.max_length - self.rest_length);
        // eq. 1, T_P = T_max (exp(K_sh s) - 1) / (exp(K_sh) - 1)
        t_max * (self.k_sh * s).exp_m1() / self.exp_k_minus_1
    }

    /// Viscous force T_V = b dx/dt (eq. 1).
    #[inline]
    pub fn viscous(&self, dx_dt: f64) -> f64 {
        self.viscosity * dx_dt
    }

    /// Total force T = T_A + T_P + T_V.
    #[inline]
    pub fn force(&self, a: f64, t_max: f64, x: f64, dx_dt: f64) -> f64 {
        self.active(a, t_max, x) + self.passive(t_max, x) + self.viscous(dx_dt)
    }

    /// Agonist length for joint angle `q` in the range `[lo, hi]`: maps linearly from
    /// `min_length` at `lo` to `max_length` at `hi` (SPEC.md section 3: the elbow's agonist is
    /// 3.7 when fully extended at 0). Returns the length and dlength/dq.
    #[inline]
    pub fn agonist_length(&self, q: f64, lo: f64, hi: f64) -> (f64, f64) {
        let k = (self.max_length - self.min_length) / (hi - lo);
        (self.min_length + k * (q - lo), k)
    }

    /// Antagonist length: the mirror image, `max_length` at `lo`, `min_length` at `hi`.
    #[inline]
    pub fn antagonist_length(&self, q: f64, lo: f64, hi: f64) -> (f64, f64) {
        let k = (self.max_length - self.min_length) / (hi - lo);
        (self.max_length - k * (q - lo), -k)
    }

    /// Net torque of one joint's antagonist pair, N·m, for activations `a_ag`, `a_ant`, joint
    /// angle `q` and speed `qdot` in range `[lo, hi]`. Each muscle pulls to shorten itself:
    /// the agonist lengthens with q, so its force drives q down, and the antagonist's drives
    /// it up: torque = (F_antagonist - F_agonist) * scale (SPEC.md section 3, decision).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn pair_torque(
        &self,
        a_ag: f64,
        a_ant: f64,
        t_max: f64,
        q: f64,
        qdot: f64,
        lo: f64,
        hi: f64,
        scale: f64,
    ) -> f64 {
        let (x_ag, k_ag) = self.agonist_length(q, lo, hi);
        let (x_ant, k_ant) = self.antagonist_length(q, lo, hi);
        let f_ag = self.force(a_ag, t_max, x_ag, k_ag * qdot);
        let f_ant = self.force(a_ant, t_max, x_ant, k_ant * qdot);
        (f_ant - f_ag) * scale
    }

    /// The angle in `[lo, hi]` at which the pair's static torque (no velocity) is zero, found
    /// by bisection; used by the PD ablation so that it keeps the muscles' equilibrium points.
    pub fn equilibrium_angle(&self, a_ag: f64, a_ant: f64, t_max: f64, lo: f64, hi: f64) -> f64 {
        let f = |q: f64| self.pair_torque(a_ag, a_ant, t_max, q, 0.0, lo, hi, 1.0);
        let (mut l, mut h) = (lo, hi);
        let (fl, fh) = (f(l), f(h));
        if fl <= 0.0 {
            return lo;
        }
        if fh >= 0.0 {
            return hi;
        }
        // torque decreases with q (the agonist stretches): fl > 0 > fh.
        for _ in 0..60 {
            let m = 0.5 * (l + h);
            if f(m) > 0.0 {
                l = m;
            } else {
                h = m;
            }
        }
        0.5 * (l + h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m() -> HillMuscle {
        HillMuscle::new(&MuscleConfig::default())
    }

    #[test]
    fn a_sh_matches_the_paper() {
        assert!((m().a_sh - 4.34).abs() < 0.001);
    }

    #[test]
    fn eq1_at_hand_computed_points() {
        let m = m();
        let t = 300.0;
        // x = R_L: T_A = a T_max, T_P = 0.
        for a in [0.0, 0.5, 1.0] {
            assert!((m.force(a, t, 2.5, 0.0) - a * 300.0).abs() < 1e-9);
        }
        // x = L_max: T_A = a (300 - 4.3403 * 300 * 1.44 / 6.25) = a * 0; T_P = T_max.
        let ta: f64 = 300.0 - (6.25 / 1.44) * 300.0 * 1.44 / 6.25;
        assert!(ta.abs() < 1e-9);
        for a in [0.0, 0.5, 1.0] {
            assert!((m.force(a, t, 3.7, 0.0) - 300.0).abs() < 1e-9);
        }
        // x = 1.3: (x-R_L)^2/R_L^2 = 1.44/6.25, T_A = a*300*(1 - 6.25/1.44*1.44/6.25) = 0;
        // T_P = 300 (e^-3 - 1)/(e^3 - 1) = -14.9361...
        let tp = 300.0 * ((-3.0f64).exp() - 1.0) / (3.0f64.exp() - 1.0);
        assert!((tp + 14.936).abs() < 1e-3);
        for a in [0.0, 0.5, 1.0] {
            assert!((m.force(a, t, 1.3, 0.0) - tp).abs() < 1e-9);
        }
        // x = 2.0, a = 0.5: T_A = 0.5 (300 - 4.3403*300*0.25/6.25) = 0.5*(300 - 52.083)
        let ta = 0.5 * (300.0 - (6.25 / 1.44) * 300.0 * 0.25 / 6.25);
        let tp = 300.0 * ((3.0 * -0.5 / 1.2f64).exp() - 1.0) / (3.0f64.exp() - 1.0);
        assert!((m.force(0.5, t, 2.0, 0.0) - (ta + tp)).abs() < 1e-9);
        // T_V = 0.9 v, both signs.
        assert!((m.force(0.0, t, 2.5, 2.0) - 1.8).abs() < 1e-12);
        assert!((m.force(0.0, t, 2.5, -2.0) + 1.8).abs() < 1e-12);
    }

    #[test]
    fn length_mapping_at_range_ends() {
        let m = m();
        let (lo, hi) = (-170f64.to_radians(), 0.0);
        assert!((m.agonist_length(hi, lo, hi).0 - 3.7).abs() < 1e-12);
        assert!((m.antagonist_length(hi, lo, hi).0 - 1.3).abs() < 1e-12);
        assert!((m.agonist_length(lo, lo, hi).0 - 1.3).abs() < 1e-12);
        assert!((m.antagonist_length(lo, lo, hi).0 - 3.7).abs() < 1e-12);
    }

    #[test]
    fn equal_activations_balance_mid_range() {
        let m = m();
        let q = m.equilibrium_angle(0.3, 0.3, 300.0, -1.0, 1.0);
        assert!(q.abs() < 1e-9);
        // More agonist activation pulls the equilibrium towards lo.
        assert!(m.equilibrium_angle(0.8, 0.2, 300.0, -1.0, 1.0) < -0.1);
    }

    proptest::proptest! {
        #[test]
        fn passive_force_grows_with_length(x in 1.3f64..3.69, dx in 0.001f64..0.5) {
            let m = m();
            proptest::prop_assert!(m.passive(300.0, x + dx) > m.passive(300.0, x));
        }

        #[test]
        fn active_force_is_bounded(a in 0.0f64..1.0, x in 1.3f64..3.7) {
            let f = m().active(a, 300.0, x);
            proptest::prop_assert!(f >= -1e-9 && f <= 300.0 * a + 1e-9);
        }
    }
}
