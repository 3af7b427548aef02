//! The chemical symbol each species index gets in `trajectory.xyz`.
//!
//! ASE reads the `species` column as chemical symbols (a letter such as `A`
//! is refused), and OVITO gives each distinct name its own particle type and
//! colour. So species index `s` is written as a real element symbol: the
//! first eight were chosen for default colours that OVITO (and ASE's Jmol
//! palette) render clearly apart, and are metals such nanoparticles are
//! made of; the other 110 elements follow in atomic-number order. Index
//! 0 → `Au` (gold), 1 → `W` (blue), 2 → `Ni` (green), 3 → `Fe` (orange-red),
//! 4 → `Mn` (violet), 5 → `Pd` (teal), 6 → `Ag` (pale blue-white),
//! 7 → `Pb` (dark grey). The symbols are labels only: the particle's size
//! is the `radius` column and its material is whatever the scene says.
//! Species from index 118 on (possible only with positions_m and more than
//! 118 distinct radii) are all written `X`, ASE's dummy atom; their radius
//! still tells them apart. Elsewhere (rdf.csv's `g_AB`, snapshot.svg) the
//! same species are named by letter: index 0 is `A`, 1 is `B`, ….

/// Element symbol of species index 0, 1, 2, … in `trajectory.xyz`.
pub const XYZ_SYMBOLS: [&str; 118] = [
    "Au", "W", "Ni", "Fe", "Mn", "Pd", "Ag", "Pb", "H", "He", "Li", "Be", "B", "C", "N", "O", "F",
    "Ne", "Na", "Mg", "Al", "Si", "P", "S", "Cl", "Ar", "K", "Ca", "Sc", "Ti", "V", "Cr", "Co",
    "Cu", "Zn", "Ga", "Ge", "As", "Se", "Br", "Kr", "Rb", "Sr", "Y", "Zr", "Nb", "Mo", "Tc", "Ru",
    "Rh", "Cd", "In", "Sn", "Sb", "Te", "I", "Xe", "Cs", "Ba", "La", "Ce", "Pr", "Nd", "Pm", "Sm",
    "Eu", "Gd", "Tb", "Dy", "Ho", "Er", "Tm", "Yb", "Lu", "Hf", "Ta", "Re", "Os", "Ir", "Pt", "Hg",
    "Tl", "Bi", "Po", "At", "Rn", "Fr", "Ra", "Ac", "Th", "Pa", "U", "Np", "Pu", "Am", "Cm", "Bk",
    "Cf", "Es", "Fm", "Md", "No", "Lr", "Rf", "Db", "Sg", "Bh", "Hs", "Mt", "Ds", "Rg", "Cn", "Nh",
    "Fl", "Mc", "Lv", "Ts", "Og",
];

/// The `trajectory.xyz` symbol of species index `s` (`X` from 118 on).
pub fn xyz_symbol(s: u8) -> &'static str {
    XYZ_SYMBOLS.get(usize::from(s)).copied().unwrap_or("X")
}

/// The comment line's `species_map` value for species `0..=max(species)`:
/// `0:Au 1:W` (index:symbol, space-separated).
pub fn species_map(species: &[u8]) -> String {
    let top = species.iter().copied().max().unwrap_or(0);
    (0..=top)
        .map(|s| format!("{s}:{}", xyz_symbol(s)))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symbols_are_distinct_elements() {
        let mut seen = std::collections::HashSet::new();
        for s in XYZ_SYMBOLS {
            assert!(seen.insert(s), "{s} twice");
            let c: Vec<char> = s.chars().collect();
            assert!(c[0].is_ascii_uppercase() && c[1..].iter().all(|c| c.is_ascii_lowercase()));
        }
        assert_eq!(seen.len(), 118);
        assert_eq!(
            (xyz_symbol(0), xyz_symbol(1), xyz_symbol(7)),
            ("Au", "W", "Pb")
        );
        assert_eq!(
            (xyz_symbol(117), xyz_symbol(118), xyz_symbol(255)),
            ("Og", "X", "X")
        );
        assert_eq!(species_map(&[0, 0, 0]), "0:Au");
        assert_eq!(species_map(&[1, 0]), "0:Au 1:W");
        assert_eq!(species_map(&[]), "0:Au");
    }
}
