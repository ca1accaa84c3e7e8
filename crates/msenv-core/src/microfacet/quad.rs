//! Gauss–Legendre quadrature on [0, 1].
//!
//! The `n` nodes are the roots of the Legendre polynomial `P_n` on [−1, 1],
//! found by Newton's method from Tricomi's initial guess
//! `cos(π (i − ¼)/(n + ½))`, with `P_n` and `P_n'` from the three-term
//! recurrence `(k+1) P_{k+1} = (2k+1) t P_k − k P_{k−1}`; the weights are
//! `2 / ((1 − t²) P_n'(t)²)` (Abramowitz & Stegun 25.4.29). Mapped to
//! [0, 1]: `x = (1 + t)/2`, `w/2`. The rule integrates polynomials of degree
//! `2n − 1` exactly.

use std::f64::consts::PI;

/// Nodes and weights of the `n`-point Gauss–Legendre rule on [0, 1],
/// ascending, weights summing to 1.
pub fn gauss_legendre_01(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n > 0, "a Gauss–Legendre rule needs at least one node");
    let mut xs = vec![0.0; n];
    let mut ws = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut t = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0f64, t);
            for k in 1..n {
                let p2 = ((2 * k + 1) as f64 * t * p1 - k as f64 * p0) / (k + 1) as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 1 { t } else { p1 };
            let pn1 = if n == 1 { 1.0 } else { p0 };
            // P_n'(t) = n (t P_n − P_{n−1}) / (t² − 1)
            dp = n as f64 * (t * pn - pn1) / (t * t - 1.0);
            let dt = pn / dp;
            t -= dt;
            if dt.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - t * t) * dp * dp);
        // t descends from near 1: the i-th largest root.
        xs[n - 1 - i] = 0.5 * (1.0 + t);
        ws[n - 1 - i] = 0.5 * w;
        xs[i] = 0.5 * (1.0 - t);
        ws[i] = 0.5 * w;
    }
    (xs, ws)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_is_exact_for_polynomials_of_degree_2n_minus_1() {
        for n in [1usize, 2, 5, 16, 33, 64] {
            let (x, w) = gauss_legendre_01(n);
            assert!(x.windows(2).all(|p| p[0] < p[1]), "n={n} nodes not ascending");
            for deg in 0..(2 * n) {
                let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let want = 1.0 / (deg as f64 + 1.0);
                assert!((got - want).abs() < 1e-13, "n={n} deg={deg}: {got} vs {want}");
            }
        }
        // Known 2-point rule: nodes (1 ∓ 1/√3)/2.
        let (x, w) = gauss_legendre_01(2);
        assert!((x[0] - (1.0 - 1.0 / 3f64.sqrt()) / 2.0).abs() < 1e-15 && (w[0] - 0.5).abs() < 1e-15);
    }
}
