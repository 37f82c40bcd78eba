//! # drape-forces (essay to be written)

mod ad;
mod assemble;
mod check;
mod energy;
mod error;
mod hand;
mod one_ring;
mod pattern;
mod potential;
mod projection;
mod reduced;
mod stencil;

pub use ad::Ad;
pub use assemble::{CHUNK, WAVE};
pub use check::{
    Agreement, CheckOptions, CheckReport, Checkable, CheckableTerm, StepErrors, Tolerances,
};
pub use energy::{Energy, Method, TermStats};
pub use error::{BuildError, EvalError, Quantity};
pub use hand::Hand;
pub use one_ring::{GRADIENT_STEP, HESSIAN_STEP, OneRingFd};
pub use pattern::{
    ElementBlocks, HessianPattern, HessianSink, SparseHessian, local_pairs, pairs_per_element,
};
pub use potential::{Evaluation, Potential, TermValue};
pub use projection::{Projection, hessian_eigenvalues, project_derivatives, project_hessian};
pub use reduced::ReducedAd;
pub use stencil::{CERTIFY_SHIFT, Stencil, SupportedStencil};
