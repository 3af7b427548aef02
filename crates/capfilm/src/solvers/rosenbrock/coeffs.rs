//! Coefficient sets of the Rosenbrock engine (`rosenbrock.rs`), held as data.
//!
//! The engine works in the transformed variables of Hairer & Wanner
//! (Solving ODEs II, §IV.7, eq. (7.4)–(7.5)): with U_i = Σ_{j≤i} γ_ij k_j,
//!
//! (I/(hγ) − J) U_i = f(t + α_i h, y + Σ_{j<i} a_ij U_j) + Σ_{j<i} (c_ij/h) U_j,
//! y1 = y + Σ m_i U_i,   error = Σ (m_i − m̂_i) U_i,
//!
//! where, from the published form (α, Γ, b, b̂) with Γ lower triangular and
//! γ_ii = γ: a = α Γ⁻¹, C = diag(1/γ) − Γ⁻¹, mᵀ = bᵀ Γ⁻¹, m̂ᵀ = b̂ᵀ Γ⁻¹.
//! The terms h γ_i ∂f/∂t of non-autonomous problems are omitted: our f has
//! no explicit t (a time-dependent test problem carries t as a state).
//!
//! Sources:
//! - ROS34PW2: J. Rang, L. Angermann, "New Rosenbrock W-methods of order 3
//!   for partial differential algebraic equations of index 1", BIT 45 (2005)
//!   761–787, Table for ROS34PW2 (α, Γ, b, b̂ as printed there; the same
//!   digits are in OrdinaryDiffEq.jl `generic_rosenbrock.jl`).
//! - ROS3P: J. Lang, J. Verwer, "ROS3P — an accurate third-order Rosenbrock
//!   solver designed for parabolic problems", BIT 41 (2001) 731–738:
//!   γ = 1/2 + √3/6, α21 = α31 = 1, γ21 = −1, γ31 = −γ, γ32 = 1/2 − 2γ,
//!   b = (2/3, 0, 1/3), b̂ = (1/3, 1/3, 1/3).
//! - Rodas4: E. Hairer, G. Wanner, Solving ODEs II, §VI.4 (RODAS), with the
//!   coefficients of Hairer's `rodas.f` (subroutine `ROCOE`, METH = 1), given
//!   there directly in the transformed form (a_ij, c_ij, γ = 1/4); the method
//!   is stiffly accurate: y1 = (last stage argument) + U6, error = U6.
//!
//! The unit tests transform each set back to (α, Γ, b, b̂) and check the
//! Rosenbrock order conditions (Hairer & Wanner II, Table 7.1) and, for
//! ROS34PW2, the W-method conditions (arbitrary matrix in place of J).

// The small dense formulas below index several coefficient arrays at once.
#![allow(clippy::needless_range_loop)]

/// Largest number of stages of any set.
pub const MAX_STAGES: usize = 6;

type Mat = [[f64; MAX_STAGES]; MAX_STAGES];
type Vector = [f64; MAX_STAGES];

/// A Rosenbrock coefficient set in transformed form.
#[derive(Clone, Copy, Debug)]
pub struct Coeffs {
    pub name: &'static str,
    pub stages: usize,
    /// Order of the propagated solution.
    pub order: u32,
    /// Order of the embedded solution.
    pub embedded_order: u32,
    /// Order is kept with any matrix in place of J (W-method).
    pub w_method: bool,
    pub gamma: f64,
    /// Stage arguments y + Σ a_ij U_j (strictly lower).
    pub a: Mat,
    /// Stage couplings Σ (c_ij/h) U_j (strictly lower).
    pub c: Mat,
    /// Stage times t + α_i h.
    pub alpha: Vector,
    /// Solution weights.
    pub m: Vector,
    /// Error weights m − m̂.
    pub e: Vector,
}

/// A set in the published form: α (strictly lower), Γ (lower, γ on the
/// diagonal), b, b̂.
#[derive(Clone, Copy, Debug)]
pub struct Published {
    pub stages: usize,
    pub alpha: Mat,
    pub gam: Mat,
    pub b: Vector,
    pub bhat: Vector,
}

/// Inverse of a lower-triangular s×s matrix by forward substitution.
fn inv_lower(l: &Mat, s: usize) -> Mat {
    let mut x = [[0.0; MAX_STAGES]; MAX_STAGES];
    for col in 0..s {
        for i in col..s {
            let mut acc = if i == col { 1.0 } else { 0.0 };
            for (k, xk) in x.iter().enumerate().take(i).skip(col) {
                acc -= l[i][k] * xk[col];
            }
            x[i][col] = acc / l[i][i];
        }
    }
    x
}

fn mat_mul(p: &Mat, q: &Mat, s: usize) -> Mat {
    let mut r = [[0.0; MAX_STAGES]; MAX_STAGES];
    for i in 0..s {
        for j in 0..s {
            r[i][j] = (0..s).map(|k| p[i][k] * q[k][j]).sum();
        }
    }
    r
}

/// vᵀ P.
fn vec_mul(v: &Vector, p: &Mat, s: usize) -> Vector {
    let mut r = [0.0; MAX_STAGES];
    for (j, rj) in r.iter_mut().enumerate().take(s) {
        *rj = (0..s).map(|i| v[i] * p[i][j]).sum();
    }
    r
}

impl Coeffs {
    /// Transformed coefficients from the published form (HW II (7.4)).
    fn from_published(
        name: &'static str,
        p: &Published,
        order: u32,
        embedded_order: u32,
        w_method: bool,
    ) -> Self {
        let s = p.stages;
        let gamma = p.gam[0][0];
        let ginv = inv_lower(&p.gam, s);
        let a = mat_mul(&p.alpha, &ginv, s);
        let mut c = [[0.0; MAX_STAGES]; MAX_STAGES];
        for i in 0..s {
            for j in 0..i {
                c[i][j] = -ginv[i][j];
            }
        }
        let mut alpha = [0.0; MAX_STAGES];
        for (i, al) in alpha.iter_mut().enumerate().take(s) {
            *al = p.alpha[i][..i].iter().sum();
        }
        let m = vec_mul(&p.b, &ginv, s);
        let mh = vec_mul(&p.bhat, &ginv, s);
        let mut e = [0.0; MAX_STAGES];
        for i in 0..s {
            e[i] = m[i] - mh[i];
        }
        Coeffs {
            name,
            stages: s,
            order,
            embedded_order,
            w_method,
            gamma,
            a,
            c,
            alpha,
            m,
            e,
        }
    }

    /// The published form (α, Γ, b, b̂) of this set (inverse of the
    /// transformation; used by the order-condition tests).
    pub fn published(&self) -> Published {
        let s = self.stages;
        let mut ginv = [[0.0; MAX_STAGES]; MAX_STAGES];
        for i in 0..s {
            for j in 0..i {
                ginv[i][j] = -self.c[i][j];
            }
            ginv[i][i] = 1.0 / self.gamma;
        }
        let gam = inv_lower(&ginv, s);
        let alpha = mat_mul(&self.a, &gam, s);
        let b = vec_mul(&self.m, &gam, s);
        let mut mh = [0.0; MAX_STAGES];
        for i in 0..s {
            mh[i] = self.m[i] - self.e[i];
        }
        let bhat = vec_mul(&mh, &gam, s);
        Published {
            stages: s,
            alpha,
            gam,
            b,
            bhat,
        }
    }

    /// Stage i evaluates f at the same point as stage i − 1 (its f is reused).
    pub fn same_point(&self, i: usize) -> bool {
        i >= 2
            && self.alpha[i] == self.alpha[i - 1]
            && self.a[i][i - 1] == 0.0
            && (0..i - 1).all(|j| self.a[i][j] == self.a[i - 1][j])
    }
}

/// Rows of a lower-triangular matrix, padded to MAX_STAGES.
fn mat(rows: &[&[f64]]) -> Mat {
    let mut m = [[0.0; MAX_STAGES]; MAX_STAGES];
    for (i, r) in rows.iter().enumerate() {
        m[i][..r.len()].copy_from_slice(r);
    }
    m
}

fn vector(v: &[f64]) -> Vector {
    let mut r = [0.0; MAX_STAGES];
    r[..v.len()].copy_from_slice(v);
    r
}

/// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3(2), stiffly
/// accurate, L-stable, W-method.
#[allow(clippy::excessive_precision)] // the digits as published
pub fn ros34pw2() -> Coeffs {
    let g = 4.358_665_215_084_590e-1;
    let p = Published {
        stages: 4,
        alpha: mat(&[
            &[],
            &[8.717_330_430_169_180_1e-1],
            &[8.445_706_001_536_942_3e-1, -1.129_906_423_648_418_5e-1],
            &[0.0, 0.0, 1.0],
        ]),
        gam: mat(&[
            &[g],
            &[-8.717_330_430_169_180_1e-1, g],
            &[-9.033_805_701_304_408_2e-1, 5.418_067_238_809_532_6e-2, g],
            &[
                2.421_238_070_609_534_6e-1,
                -1.223_250_583_904_514_7,
                5.452_602_553_351_021_4e-1,
                g,
            ],
        ]),
        b: vector(&[
            2.421_238_070_609_534_6e-1,
            -1.223_250_583_904_514_7,
            1.545_260_255_335_102_0,
            4.358_665_215_084_590_0e-1,
        ]),
        bhat: vector(&[
            3.781_090_314_581_936_9e-1,
            -9.604_229_221_242_317_8e-2,
            0.5,
            2.179_332_607_542_295_0e-1,
        ]),
    };
    Coeffs::from_published("ros34pw2", &p, 3, 2, true)
}

/// ROS3P (Lang & Verwer 2001): 3 stages (stages 2 and 3 share their f),
/// order 3(2), A-stable, not a W-method.
pub fn ros3p() -> Coeffs {
    let g = 0.5 + 3f64.sqrt() / 6.0;
    let p = Published {
        stages: 3,
        alpha: mat(&[&[], &[1.0], &[1.0, 0.0]]),
        gam: mat(&[&[g], &[-1.0, g], &[-g, 0.5 - 2.0 * g, g]]),
        b: vector(&[2.0 / 3.0, 0.0, 1.0 / 3.0]),
        bhat: vector(&[1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0]),
    };
    Coeffs::from_published("ros3p", &p, 3, 2, false)
}

/// Rodas4 (Hairer & Wanner, `rodas.f` METH = 1): 6 stages, order 4(3),
/// stiffly accurate, L-stable.
#[allow(clippy::excessive_precision)] // the digits of rodas.f
pub fn rodas4() -> Coeffs {
    let a5: [f64; 4] = [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
    ];
    let a = mat(&[
        &[],
        &[1.544],
        &[0.946_678_528_081_582_6, 0.255_701_169_898_328_4],
        &[
            3.314_825_187_068_521,
            2.896_124_015_972_201,
            0.998_641_913_997_781_7,
        ],
        &a5,
        &[a5[0], a5[1], a5[2], a5[3], 1.0],
    ]);
    let c = mat(&[
        &[],
        &[-5.6688],
        &[-2.430_093_356_833_875, -0.206_359_915_709_191_5],
        &[
            -0.107_352_905_815_137_5,
            -9.594_562_251_023_355,
            -20.470_286_148_096_16,
        ],
        &[
            7.496_443_313_967_647,
            -10.246_804_314_643_52,
            -33.999_903_528_199_05,
            11.708_908_932_061_6,
        ],
        &[
            8.083_246_795_921_522,
            -7.981_132_988_064_893,
            -31.521_594_328_743_71,
            16.319_305_431_231_36,
            -6.058_818_238_834_054,
        ],
    ]);
    Coeffs {
        name: "rodas4",
        stages: 6,
        order: 4,
        embedded_order: 3,
        w_method: false,
        gamma: 0.25,
        a,
        c,
        alpha: vector(&[0.0, 0.386, 0.21, 0.63, 1.0, 1.0]),
        m: vector(&[a5[0], a5[1], a5[2], a5[3], 1.0, 1.0]),
        e: vector(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Residuals of the Rosenbrock order conditions up to `order` for the
    /// weights `b` (HW II Table 7.1; β = α + Γ, β'_i = Σ_{j<i} β_ij).
    fn rosenbrock_conditions(p: &Published, b: &Vector, order: u32) -> Vec<f64> {
        let s = p.stages;
        let g = p.gam[0][0];
        let beta = |i: usize, j: usize| p.alpha[i][j] + p.gam[i][j];
        let al: Vec<f64> = (0..s).map(|i| p.alpha[i][..i].iter().sum()).collect();
        let bp: Vec<f64> = (0..s).map(|i| (0..i).map(|j| beta(i, j)).sum()).collect();
        let sum = |f: &dyn Fn(usize) -> f64| (0..s).map(|i| b[i] * f(i)).sum::<f64>();
        let mut r = vec![sum(&|_| 1.0) - 1.0];
        if order >= 2 {
            r.push(sum(&|i| bp[i]) - (0.5 - g));
        }
        if order >= 3 {
            r.push(sum(&|i| al[i] * al[i]) - 1.0 / 3.0);
            let t = sum(&|i| (0..i).map(|j| beta(i, j) * bp[j]).sum());
            r.push(t - (1.0 / 6.0 - g + g * g));
        }
        if order >= 4 {
            r.push(sum(&|i| al[i].powi(3)) - 0.25);
            let t = sum(&|i| al[i] * (0..i).map(|k| p.alpha[i][k] * bp[k]).sum::<f64>());
            r.push(t - (1.0 / 8.0 - g / 3.0));
            let t = sum(&|i| (0..i).map(|k| beta(i, k) * al[k] * al[k]).sum());
            r.push(t - (1.0 / 12.0 - g / 3.0));
            let t = sum(&|i| {
                (0..i)
                    .map(|k| beta(i, k) * (0..k).map(|l| beta(k, l) * bp[l]).sum::<f64>())
                    .sum()
            });
            r.push(t - (1.0 / 24.0 - g / 2.0 + 1.5 * g * g - g.powi(3)));
        }
        r
    }

    /// Residuals of the W-method conditions up to order 3 (the matrix A in
    /// place of J is arbitrary): with d_i = Σ_{j≤i} γ_ij,
    /// Σb = 1; Σ b α_i = 1/2, Σ b d = 0; Σ b α² = 1/3, Σ b α_ij α_j = 1/6,
    /// Σ b α_ij d_j = 0, Σ b γ_ij α_j = 0, Σ b γ_ij d_j = 0.
    fn w_conditions(p: &Published, b: &Vector, order: u32) -> Vec<f64> {
        let s = p.stages;
        let al: Vec<f64> = (0..s).map(|i| p.alpha[i][..i].iter().sum()).collect();
        let d: Vec<f64> = (0..s).map(|i| p.gam[i][..=i].iter().sum()).collect();
        let sum = |f: &dyn Fn(usize) -> f64| (0..s).map(|i| b[i] * f(i)).sum::<f64>();
        let mut r = vec![sum(&|_| 1.0) - 1.0];
        if order >= 2 {
            r.push(sum(&|i| al[i]) - 0.5);
            r.push(sum(&|i| d[i]));
        }
        if order >= 3 {
            r.push(sum(&|i| al[i] * al[i]) - 1.0 / 3.0);
            r.push(sum(&|i| (0..i).map(|j| p.alpha[i][j] * al[j]).sum()) - 1.0 / 6.0);
            r.push(sum(&|i| (0..i).map(|j| p.alpha[i][j] * d[j]).sum()));
            r.push(sum(&|i| (0..=i).map(|j| p.gam[i][j] * al[j]).sum()));
            r.push(sum(&|i| (0..=i).map(|j| p.gam[i][j] * d[j]).sum()));
        }
        r
    }

    fn assert_small(name: &str, what: &str, r: &[f64], tol: f64) {
        for (k, v) in r.iter().enumerate() {
            assert!(v.abs() < tol, "{name} {what}: condition {k} residual {v:e}");
        }
    }

    #[test]
    fn order_conditions_hold() {
        for (co, tol) in [(ros34pw2(), 1e-14), (ros3p(), 1e-14), (rodas4(), 1e-12)] {
            let p = co.published();
            let r = rosenbrock_conditions(&p, &p.b, co.order);
            assert_small(co.name, "solution", &r, tol);
            let r = rosenbrock_conditions(&p, &p.bhat, co.embedded_order);
            assert_small(co.name, "embedded", &r, tol);
            // the embedded pair really differs in order: the next condition fails
            let r = rosenbrock_conditions(&p, &p.bhat, co.embedded_order + 1);
            assert!(r.iter().any(|v| v.abs() > 1e-4), "{}", co.name);
            // consistent stage times: α_i = Σ_j α_ij
            for i in 0..co.stages {
                let s: f64 = p.alpha[i][..i].iter().sum();
                assert!((s - co.alpha[i]).abs() < 1e-12, "{} α_{i}", co.name);
            }
        }
    }

    #[test]
    fn ros34pw2_is_a_w_method_and_ros3p_is_not() {
        let co = ros34pw2();
        let p = co.published();
        assert_small(co.name, "W", &w_conditions(&p, &p.b, 3), 1e-14);
        assert_small(co.name, "W embedded", &w_conditions(&p, &p.bhat, 2), 1e-14);
        let q = ros3p().published();
        assert!(w_conditions(&q, &q.b, 3).iter().any(|v| v.abs() > 1e-3));
    }

    /// (b − b̂)ᵀ B^k 𝟙 for k = 0..6, B = α + Γ: the error estimate of the
    /// linear problem y' = λy is Σ_k z^{k+1} (b − b̂)ᵀ B^k 𝟙.
    fn linear_estimate_terms(co: &Coeffs) -> Vec<f64> {
        let p = co.published();
        let s = co.stages;
        let mut v = [1.0; MAX_STAGES];
        let mut out = Vec::new();
        for _ in 0..6 {
            out.push((0..s).map(|i| (p.b[i] - p.bhat[i]) * v[i]).sum());
            let mut w = [0.0; MAX_STAGES];
            for i in 0..s {
                w[i] = (0..=i).map(|j| (p.alpha[i][j] + p.gam[i][j]) * v[j]).sum();
            }
            v = w;
        }
        out
    }

    #[test]
    fn ros3p_error_estimate_vanishes_on_linear_problems() {
        // ROS3P: b − b̂ = (1/3, −1/3, 0) and rows 1, 2 of B are γe1, γe2, so
        // every term is zero: R(z) ≡ R̂(z) and the estimate sees no linear
        // dynamics at all. The other two sets see them from the z^{p̂+1} term.
        let t = linear_estimate_terms(&ros3p());
        assert!(t.iter().all(|v| v.abs() < 1e-14), "{t:?}");
        for co in [ros34pw2(), rodas4()] {
            let t = linear_estimate_terms(&co);
            let k = co.embedded_order as usize;
            assert!(t[..k].iter().all(|v| v.abs() < 1e-12), "{}: {t:?}", co.name);
            assert!(t[k].abs() > 1e-3, "{}: {t:?}", co.name);
        }
    }

    #[test]
    fn rodas4_published_form_matches_hairer_gamma_sums() {
        // rodas.f lists γ_i = Σ_j γ_ij as D1..D4 = 0.25, −0.1043, 0.1035, −0.0362
        let p = rodas4().published();
        let d: Vec<f64> = (0..6).map(|i| p.gam[i][..=i].iter().sum()).collect();
        for (k, want) in [0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0]
            .iter()
            .enumerate()
        {
            assert!((d[k] - want).abs() < 1e-12, "d{k} = {}", d[k]);
        }
        // stiffly accurate: b is the last row of β = α + Γ
        for j in 0..6 {
            assert!((p.b[j] - (p.alpha[5][j] + p.gam[5][j])).abs() < 1e-12);
        }
    }

    #[test]
    fn transformation_round_trips_and_reuse_is_detected() {
        let co = ros34pw2();
        let back = Coeffs::from_published("x", &co.published(), 3, 2, true);
        for i in 0..4 {
            assert!((back.m[i] - co.m[i]).abs() < 1e-13);
            assert!((back.e[i] - co.e[i]).abs() < 1e-13);
            for j in 0..4 {
                assert!((back.a[i][j] - co.a[i][j]).abs() < 1e-13);
                assert!((back.c[i][j] - co.c[i][j]).abs() < 1e-12);
            }
        }
        let r = ros3p();
        assert!(r.same_point(2) && !r.same_point(1));
        assert!((1..6).all(|i| !rodas4().same_point(i)));
        assert!((1..4).all(|i| !co.same_point(i)));
    }
}
