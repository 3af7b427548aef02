//! The paper's six systems as built-in scenes (`data/scenes/`, embedded so
//! that the binary needs no files): the reproduction runs them, and a sweep
//! or `capfilm run` may name one instead of a scene file.

/// One of the paper's systems.
#[derive(Clone, Copy, Debug)]
pub struct SystemDef {
    pub name: &'static str,
    pub toml: &'static str,
    pub binary: bool,
}

/// The six systems of the paper, mono first.
pub const SYSTEMS: [SystemDef; 6] = [
    SystemDef {
        name: "mono-80nm",
        toml: include_str!("../../data/scenes/mono-80nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "mono-100nm",
        toml: include_str!("../../data/scenes/mono-100nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "mono-120nm",
        toml: include_str!("../../data/scenes/mono-120nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "binary-80-100nm",
        toml: include_str!("../../data/scenes/binary-80-100nm.toml"),
        binary: true,
    },
    SystemDef {
        name: "binary-100-120nm",
        toml: include_str!("../../data/scenes/binary-100-120nm.toml"),
        binary: true,
    },
    SystemDef {
        name: "binary-80-120nm",
        toml: include_str!("../../data/scenes/binary-80-120nm.toml"),
        binary: true,
    },
];

/// The built-in system called `name`, if there is one.
pub fn by_name(name: &str) -> Option<&'static SystemDef> {
    SYSTEMS.iter().find(|s| s.name == name)
}
