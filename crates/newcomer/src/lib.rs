//! # drape-newcomer: the documentation, compiled as a new user meets it
//!
//! A researcher who starts with drape writes a crate that depends on `drape`, the facade, and nothing
//! else, then copies the examples of the guides. Doc examples compiled inside the workspace's own crates
//! see those crates' dependencies (`drape_energy`, `nalgebra`, ...), names a user of the facade cannot
//! import; such examples drift silently. This crate's only dependency is `drape`, so its doctests see
//! exactly what a user sees.
//!
//! **Every guide is a doctest.** Each `docs/*.md` is included below as the documentation of a hidden
//! module, so every Rust code block in the guides is compiled and run by `cargo test -p drape-newcomer
//! --doc`. Blocks that are not Rust say so (`text`, `toml`, `sh`); a fragment that cannot stand alone is
//! made whole with hidden `# ` lines rather than marked `ignore`. `tests/docs_are_compiled.rs` fails when
//! a guide with a Rust block is added to `docs/` without being included here.
//!
//! Three guides are left out: `bending.md`, `membrane.md` and `springs.md` hold no Rust,
//! only formulas set as indented blocks, which rustdoc would compile as Rust. Should one of them gain a
//! fenced Rust example, the scan test asks for it to be included (and its formulas fenced as `text`).
//!
//! **A new user's first programs are tests.** `tests/` holds the programs a new user wrote against the
//! facade: a 32^2 cloth stepped by backward Euler with a callback that reads the energies
//! (`first_cloth.rs`), AD against one-ring finite differences for neo-Hookean (`ad_vs_fd.rs`), a custom
//! area-penalty term through the derivative check and a static solve (`first_custom_term.rs`), and the prelude
//! as a whole simulation needs it (`prelude.rs`).

#[doc = include_str!("../../../docs/adding-a-term.md")]
#[doc(hidden)]
pub mod adding_a_term {}

#[doc = include_str!("../../../docs/architecture.md")]
#[doc(hidden)]
pub mod architecture {}

#[doc = include_str!("../../../docs/cli.md")]
#[doc(hidden)]
pub mod cli {}

#[doc = include_str!("../../../docs/converge.md")]
#[doc(hidden)]
pub mod converge {}

#[doc = include_str!("../../../docs/forces.md")]
#[doc(hidden)]
pub mod forces {}

#[doc = include_str!("../../../docs/integrators.md")]
#[doc(hidden)]
pub mod integrators {}

#[doc = include_str!("../../../docs/mesh.md")]
#[doc(hidden)]
pub mod mesh {}

#[doc = include_str!("../../../docs/performance.md")]
#[doc(hidden)]
pub mod performance {}

#[doc = include_str!("../../../docs/robustness.md")]
#[doc(hidden)]
pub mod robustness {}

#[doc = include_str!("../../../docs/scene-format.md")]
#[doc(hidden)]
pub mod scene_format {}

#[doc = include_str!("../../../docs/shells.md")]
#[doc(hidden)]
pub mod shells {}

#[doc = include_str!("../../../docs/stability.md")]
#[doc(hidden)]
pub mod stability {}

#[doc = include_str!("../../../docs/validation.md")]
#[doc(hidden)]
pub mod validation {}
