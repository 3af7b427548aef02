//! Butcher tableaux held as data (as in diffsol's `tableau.rs`): the explicit
//! Runge–Kutta engine in `erk.rs` runs any of them.
#![allow(clippy::excessive_precision)]

/// How a tableau estimates its local error.
#[derive(Clone, Copy, Debug)]
pub enum ErrorEstimate {
    /// Fixed-step method.
    None,
    /// Embedded pair: err = h Σ e_i k_i with e = b − b̂.
    Embedded(&'static [f64]),
    /// DOP853: a 5th-order estimate corrected by a 3rd-order one,
    /// err = h ‖e5‖² / sqrt(‖e5‖² + 0.01 ‖e3‖²) (Hairer's dop853.f).
    Dop853,
}

/// An explicit Runge–Kutta method.
#[derive(Clone, Copy, Debug)]
pub struct Tableau {
    pub name: &'static str,
    /// Order of the propagated solution.
    pub order: u32,
    /// Exponent denominator of the step-size controller (lower order + 1).
    pub controller_order: u32,
    /// Rows of the strictly lower-triangular matrix a (row s has s entries).
    pub a: &'static [&'static [f64]],
    pub b: &'static [f64],
    pub c: &'static [f64],
    pub error: ErrorEstimate,
    /// The last stage is evaluated at the new solution (first same as last).
    pub fsal: bool,
    /// Dormand–Prince 5(4) dense-output coefficients.
    pub dense_dopri5: bool,
}

impl Tableau {
    pub fn stages(&self) -> usize {
        self.b.len()
    }
}

/// Explicit Euler, order 1.
pub const EULER: Tableau = Tableau {
    name: "euler",
    order: 1,
    controller_order: 1,
    a: &[&[]],
    b: &[1.0],
    c: &[0.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense_dopri5: false,
};

/// Heun's method (explicit trapezoid), order 2.
pub const HEUN: Tableau = Tableau {
    name: "heun",
    order: 2,
    controller_order: 2,
    a: &[&[], &[1.0]],
    b: &[0.5, 0.5],
    c: &[0.0, 1.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense_dopri5: false,
};

/// Classical Runge–Kutta, order 4.
pub const RK4: Tableau = Tableau {
    name: "rk4",
    order: 4,
    controller_order: 4,
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    c: &[0.0, 0.5, 0.5, 1.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense_dopri5: false,
};

/// Dormand & Prince (1980) 5(4), FSAL, with Shampine's 4th-order dense output.
pub const DOPRI5: Tableau = Tableau {
    name: "dopri5",
    order: 5,
    controller_order: 5,
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    error: ErrorEstimate::Embedded(&[
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ]),
    fsal: true,
    dense_dopri5: true,
};

/// Dense-output coefficients d_i of DOPRI5 (Hairer's dopri5.f).
pub const DOPRI5_D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Dormand & Prince 8(5,3) (Hairer's dop853.f): 12 stages, the 13th
/// evaluation at the new point is reused as the next first stage.
pub const DOP853: Tableau = Tableau {
    name: "dop853",
    order: 8,
    controller_order: 8,
    a: &DOP853_A,
    b: &DOP853_B,
    c: &DOP853_C,
    error: ErrorEstimate::Dop853,
    fsal: false,
    dense_dopri5: false,
};

// DOP853 coefficients (Hairer, Nørsett & Wanner, Solving ODEs I, 2nd ed.; dop853.f),
// copied digit for digit from the published Fortran code.
#[rustfmt::skip]
pub const DOP853_A: [&[f64]; 12] = [
    &[],
    &[5.26001519587677318785587544488e-2],
    &[1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2],
    &[2.95875854768068491816892993775e-2, 0.0, 8.87627564304205475450678981324e-2],
    &[2.41365134159266685502369798665e-1, 0.0, -8.84549479328286085344864962717e-1, 9.24834003261792003115737966543e-1],
    &[3.7037037037037037037037037037e-2, 0.0, 0.0, 1.70828608729473871279604482173e-1, 1.25467687566822425016691814123e-1],
    &[3.7109375e-2, 0.0, 0.0, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2, -1.7578125e-2],
    &[3.70920001185047927108779319836e-2, 0.0, 0.0, 1.70383925712239993810214054705e-1, 1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2, 8.27378916381402288758473766002e-3],
    &[6.24110958716075717114429577812e-1, 0.0, 0.0, -3.36089262944694129406857109825e0, -8.68219346841726006818189891453e-1, 2.75920996994467083049415600797e1, 2.01540675504778934086186788979e1, -4.34898841810699588477366255144e1],
    &[4.77662536438264365890433908527e-1, 0.0, 0.0, -2.48811461997166764192642586468e0, -5.90290826836842996371446475743e-1, 2.12300514481811942347288949897e1, 1.52792336328824235832596922938e1, -3.32882109689848629194453265587e1, -2.03312017085086261358222928593e-2],
    &[-9.3714243008598732571704021658e-1, 0.0, 0.0, 5.18637242884406370830023853209e0, 1.09143734899672957818500254654e0, -8.14978701074692612513997267357e0, -1.85200656599969598641566180701e1, 2.27394870993505042818970056734e1, 2.49360555267965238987089396762e0, -3.0467644718982195003823669022e0],
    &[2.27331014751653820792359768449e0, 0.0, 0.0, -1.05344954667372501984066689879e1, -2.00087205822486249909675718444e0, -1.79589318631187989172765950534e1, 2.79488845294199600508499808837e1, -2.85899827713502369474065508674e0, -8.87285693353062954433549289258e0, 1.23605671757943030647266201528e1, 6.43392746015763530355970484046e-1],
];
#[rustfmt::skip]
pub const DOP853_C: [f64; 12] = [0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01, 0.118350341907227396726757197510e+00, 0.281649658092772603273242802490e+00, 0.333333333333333333333333333333e+00, 0.25e+00, 0.307692307692307692307692307692e+00, 0.651282051282051282051282051282e+00, 0.6e+00, 0.857142857142857142857142857142e+00, 1.0];
#[rustfmt::skip]
pub const DOP853_B: [f64; 12] = [5.42937341165687622380535766363e-2, 0.0, 0.0, 0.0, 0.0, 4.45031289275240888144113950566e0, 1.89151789931450038304281599044e0, -5.8012039600105847814672114227e0, 3.1116436695781989440891606237e-1, -1.52160949662516078556178806805e-1, 2.01365400804030348374776537501e-1, 4.47106157277725905176885569043e-2];
#[rustfmt::skip]
pub const DOP853_BHH: [f64; 3] = [0.244094488188976377952755905512e+00, 0.733846688281611857341361741547e+00, 0.220588235294117647058823529412e-01];
#[rustfmt::skip]
pub const DOP853_E: [f64; 12] = [0.1312004499419488073250102996e-01, 0.0, 0.0, 0.0, 0.0, -0.1225156446376204440720569753e+01, -0.4957589496572501915214079952e+00, 0.1664377182454986536961530415e+01, -0.3503288487499736816886487290e+00, 0.3341791187130174790297318841e+00, 0.8192320648511571246570742613e-01, -0.2235530786388629525884427845e-01];

#[cfg(test)]
mod tests {
    use super::*;

    /// Order conditions up to order 4 (b·1 = 1, b·c = 1/2, b·c² = 1/3,
    /// b·Ac = 1/6) and row sums c_i = Σ a_ij.
    #[test]
    fn tableaux_are_consistent() {
        for t in [EULER, HEUN, RK4, DOPRI5, DOP853] {
            let s = t.stages();
            assert_eq!(t.a.len(), s, "{}", t.name);
            for (i, row) in t.a.iter().enumerate() {
                let sum: f64 = row.iter().sum();
                assert!((sum - t.c[i]).abs() < 1e-14, "{} row {i}", t.name);
            }
            let b1: f64 = t.b.iter().sum();
            assert!((b1 - 1.0).abs() < 1e-14, "{}", t.name);
            if t.order >= 2 {
                let bc: f64 = (0..s).map(|i| t.b[i] * t.c[i]).sum();
                assert!((bc - 0.5).abs() < 1e-14, "{}", t.name);
            }
            if t.order >= 4 {
                let bc2: f64 = (0..s).map(|i| t.b[i] * t.c[i] * t.c[i]).sum();
                let bac: f64 = (0..s)
                    .map(|i| {
                        t.b[i]
                            * t.a[i]
                                .iter()
                                .enumerate()
                                .map(|(j, a)| a * t.c[j])
                                .sum::<f64>()
                    })
                    .sum();
                assert!((bc2 - 1.0 / 3.0).abs() < 1e-13, "{}", t.name);
                assert!((bac - 1.0 / 6.0).abs() < 1e-13, "{}", t.name);
            }
            if let ErrorEstimate::Embedded(e) = t.error {
                let se: f64 = e.iter().sum();
                assert!(se.abs() < 1e-15, "{}: Σ e = {se}", t.name);
            }
        }
    }
}
