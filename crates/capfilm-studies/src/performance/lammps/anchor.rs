//! The paper scene as LAMMPS runs it ([`AnchorScene`]), from capfilm's own
//! set-up: the pair table, the data file and the input script.

use capfilm::error::{Error, Result};
use capfilm::forces::capillary::CapillaryForm;
use capfilm::forces::{At, Capillary, Contact, PairLaw};
use capfilm::init::initial_positions;
use capfilm::scene::Resolved;
use capfilm::setup::build_system;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Cut-off of the capillary 1/L in the LAMMPS table, m.
pub const CUTOFF_M: f64 = 2e-6;
/// Name of the table keyword in the table file.
pub const TABLE_KEYWORD: &str = "CAPFILM";

/// The paper scene as LAMMPS needs it, from capfilm's own set-up.
#[derive(Clone, Debug)]
pub struct AnchorScene {
    pub n: usize,
    pub side: f64,
    pub radius: f64,
    pub mass: f64,
    /// ζ = 6πμR, kg/s (`fix brownian` gamma_t).
    pub zeta: f64,
    pub temperature_k: f64,
    pub dt: f64,
    pub seed: u64,
    /// C = 2πγ Q², N·m (F = C/L attraction).
    pub c: f64,
    /// Contact spring k_p, N/m.
    pub spring: f64,
    pub positions: Vec<[f64; 2]>,
    /// capfilm's own laws (for the force check).
    pub capillary: Capillary,
    pub contact: Contact,
    /// Table points N.
    pub table_points: usize,
    /// Inner table bound r_lo, m.
    pub r_lo: f64,
}

impl AnchorScene {
    /// The anchor scene of a resolved capfilm scene: mono-disperse, periodic,
    /// capillary in the 1/L form and contact on.
    pub fn from_resolved(r: &Resolved) -> Result<Self> {
        let (sys, _) = build_system(r)?;
        let p = &sys.particles;
        let radius = p.radius[0];
        if p.radius.iter().any(|&x| x != radius) {
            return Err(Error::Input(
                "the LAMMPS anchor needs a mono-disperse scene (one entry in particles.radii_m)"
                    .into(),
            ));
        }
        if !sys.bbox.is_periodic() {
            return Err(Error::Input(
                "the LAMMPS anchor needs box.boundary = \"periodic\"".into(),
            ));
        }
        let capillary = sys.forces.capillary.clone().ok_or_else(|| {
            Error::Input("the LAMMPS anchor needs capillary.enabled = true".into())
        })?;
        if capillary.form != CapillaryForm::Asymptotic {
            return Err(Error::Input(
                "the LAMMPS anchor tabulates the 1/L capillary form; set capillary.model = \"asymptotic\" (or \"auto\" where it chooses 1/L)".into(),
            ));
        }
        let contact = sys
            .forces
            .contact
            .ok_or_else(|| Error::Input("the LAMMPS anchor needs contact.enabled = true".into()))?;
        if 2.0 * radius >= CUTOFF_M {
            return Err(Error::Input(format!(
                "the LAMMPS anchor needs a contact distance 2R below the 2 µm cut-off (R = {radius:e} m)"
            )));
        }
        let s = &r.scene;
        // r = 2R on a node: with M = (rc² − r_lo²)/(4R² − r_lo²) an integer
        // and N − 1 a multiple of M. r_lo² = (4R² M − rc²)/(M − 1) grows with
        // M towards 4R²; the smallest M > rc²/(4R²) with r_lo ≥ 0.1 R (M = 101,
        // r_lo = 0.2 R at the paper's R = 100 nm). Overdamped LAMMPS pairs do
        // reach r < R (the unscreened 1/L sum over every pair within 2 µm
        // squeezes clusters against the 1 N/m spring), so r_lo stays well
        // below R.
        let (rc2, d2) = (CUTOFF_M * CUTOFF_M, 4.0 * radius * radius);
        let mut m = (rc2 / d2).floor() as usize + 1;
        let lo2 = |m: usize| (d2 * m as f64 - rc2) / (m as f64 - 1.0);
        while lo2(m) < 0.01 * radius * radius {
            m += 1;
        }
        let r_lo = lo2(m).sqrt();
        let table_points = (20_000 / m).max(1) * m + 1;
        Ok(AnchorScene {
            n: r.n,
            side: r.side,
            radius,
            mass: p.mass[0],
            zeta: p.zeta[0],
            temperature_k: s.liquid.temperature_k,
            dt: s.solver.dt_s,
            seed: s.seed,
            c: capillary.prefactor(0, 0),
            spring: contact.spring,
            positions: initial_positions(r)?,
            capillary,
            contact,
            table_points,
            r_lo,
        })
    }

    /// capfilm's pair force at centre distance r in LAMMPS's sign (> 0
    /// repulsive): −(1/L capillary) + spring, from capfilm's own laws.
    pub fn capfilm_force(&self, r: f64) -> f64 {
        let cap = self.capillary.force(self.c, r);
        let gap = r - 2.0 * self.radius;
        // the contact's PairLaw::force without dashpot: s > 0 attracts
        let spring = self.contact.force(&0.0, &At::new(r, gap, 0.0));
        -(cap + spring)
    }

    /// The tabulated energy (J), shifted to zero at the cut-off.
    pub fn table_energy(&self, r: f64) -> f64 {
        let d = 2.0 * self.radius - r;
        self.c * (r / CUTOFF_M).ln()
            + if d > 0.0 {
                0.5 * self.spring * d * d
            } else {
                0.0
            }
    }

    /// Squared distance of table node i.
    fn node_rsq(&self, i: usize) -> f64 {
        let lo2 = self.r_lo * self.r_lo;
        let delta = (CUTOFF_M * CUTOFF_M - lo2) / (self.table_points - 1) as f64;
        lo2 + i as f64 * delta
    }

    /// The force LAMMPS computes from the table at distance r: F/r at the
    /// nodes, linear in r² between them (`pair_table.cpp`, LINEAR).
    pub fn table_force_interpolated(&self, r: f64) -> Option<f64> {
        let lo2 = self.r_lo * self.r_lo;
        let rsq = r * r;
        if !(lo2..CUTOFF_M * CUTOFF_M).contains(&rsq) {
            return None;
        }
        let delta = (CUTOFF_M * CUTOFF_M - lo2) / (self.table_points - 1) as f64;
        let k = (((rsq - lo2) / delta) as usize).min(self.table_points - 2);
        let (s0, s1) = (self.node_rsq(k), self.node_rsq(k + 1));
        let g = |s: f64| {
            let rr = s.sqrt();
            self.capfilm_force(rr) / rr
        };
        let frac = (rsq - s0) / delta;
        let (g0, g1) = (g(s0), g(s1));
        Some((g0 + frac * (g1 - g0)) * r)
    }

    /// Bound on LAMMPS's linear interpolation error of the force at r (N):
    /// h²/8 · max|d²(F/r)/d(r²)²| over r's bin · r, with h the bin width in
    /// r² (F/r = −C/s + k (2R/√s − 1) in overlap, s = r²; both second
    /// derivatives fall with s, so the maximum is at the bin's lower end),
    /// plus 1e-12 of the two terms' magnitudes for the rounding of the
    /// tabulated values and of LAMMPS's arithmetic.
    pub fn interpolation_bound(&self, r: f64) -> f64 {
        let lo2 = self.r_lo * self.r_lo;
        let h = (CUTOFF_M * CUTOFF_M - lo2) / (self.table_points - 1) as f64;
        let k = (((r * r - lo2) / h).max(0.0) as usize).min(self.table_points - 2);
        let s0 = self.node_rsq(k);
        let spring_on = s0 < 4.0 * self.radius * self.radius;
        let g2 = 2.0 * self.c / (s0 * s0 * s0)
            + if spring_on {
                1.5 * self.spring * self.radius / (s0 * s0 * s0.sqrt())
            } else {
                0.0
            };
        let cap = self.c / r;
        let spring = (self.spring * (2.0 * self.radius - r)).max(0.0);
        h * h / 8.0 * g2 * r + 1e-12 * (cap + spring)
    }

    /// Write the table file (`RSQ` form, N nodes, r_lo to the cut-off).
    pub fn write_table(&self, path: &Path) -> Result<()> {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "# capfilm paper scene: F(r) = -C/r + k (2R - r) for r < 2R, C = {:e} N m, k = {} N/m, R = {:e} m; E shifted to 0 at {:e} m. Written by capfilm (performance::lammps), do not edit.",
            self.c, self.spring, self.radius, CUTOFF_M
        );
        let _ = writeln!(t);
        let _ = writeln!(t, "{TABLE_KEYWORD}");
        let _ = writeln!(
            t,
            "N {} RSQ {:.17e} {:.17e}",
            self.table_points, self.r_lo, CUTOFF_M
        );
        let _ = writeln!(t);
        for i in 0..self.table_points {
            let r = self.node_rsq(i).sqrt();
            let _ = writeln!(
                t,
                "{} {:.17e} {:.17e} {:.17e}",
                i + 1,
                r,
                self.table_energy(r),
                self.capfilm_force(r)
            );
        }
        write_file(path, &t)
    }

    /// Write the data file: box, N atoms of type 1 at capfilm's initial
    /// positions (ids 1..N in capfilm's order).
    pub fn write_data(&self, path: &Path) -> Result<()> {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "capfilm paper scene: {} particles, seed {} (capfilm's initial positions)\n",
            self.n, self.seed
        );
        let _ = writeln!(t, "{} atoms\n1 atom types\n", self.n);
        let _ = writeln!(t, "0 {:.17e} xlo xhi", self.side);
        let _ = writeln!(t, "0 {:.17e} ylo yhi", self.side);
        let _ = writeln!(
            t,
            "{:.17e} {:.17e} zlo zhi\n",
            -0.5 * self.side,
            0.5 * self.side
        );
        let _ = writeln!(t, "Masses\n\n1 {:.17e}\n", self.mass);
        let _ = writeln!(t, "Atoms # atomic\n");
        for (i, p) in self.positions.iter().enumerate() {
            let _ = writeln!(t, "{} 1 {:.17e} {:.17e} 0", i + 1, p[0], p[1]);
        }
        write_file(path, &t)
    }

    /// The input script: `steps` steps of `fix brownian` from `data` with
    /// `table` (file names relative to the run directory).
    pub fn input(&self, steps: u64, data: &str, table: &str) -> String {
        // skin: 0.1 µm (5 % of the cut-off); particles move ≲ 0.3 nm a step
        let skin = 0.1e-6;
        format!(
            "# capfilm paper scene under LAMMPS fix brownian (written by capfilm, performance::lammps).\n\
             # Overdamped 1/L capillary (cut at {CUTOFF_M:e} m) + contact spring; no inertia,\n\
             # lubrication, dashpot, vdW or Delaunay screening (capfilm computes those).\n\
             units si\n\
             dimension 2\n\
             boundary p p p\n\
             atom_style atomic\n\
             read_data {data}\n\
             pair_style table linear {points}\n\
             pair_coeff 1 1 {table} {TABLE_KEYWORD} {CUTOFF_M:e}\n\
             neighbor {skin:e} bin\n\
             neigh_modify every 1 delay 0 check yes\n\
             timestep {dt:e}\n\
             fix bd all brownian {temp} {seed} gamma_t {zeta:.17e} rng gaussian\n\
             fix twod all enforce2d\n\
             thermo {thermo}\n\
             run {steps}\n",
            points = self.table_points,
            dt = self.dt,
            temp = self.temperature_k,
            seed = 1000 + self.seed,
            zeta = self.zeta,
            thermo = (steps / 10).max(1),
        )
    }

    /// Write data, table and input (`in.capfilm`) into `dir`; returns the input path.
    pub fn export(&self, dir: &Path, steps: u64) -> Result<PathBuf> {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::io("create the LAMMPS directory", dir, e))?;
        self.write_data(&dir.join("capfilm.data"))?;
        self.write_table(&dir.join("capfilm.table"))?;
        let input = dir.join("in.capfilm");
        write_file(&input, &self.input(steps, "capfilm.data", "capfilm.table"))?;
        Ok(input)
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    // write to a temporary name, then rename: nothing half-written
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| Error::io("write", &tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io("rename into", path, e))
}
