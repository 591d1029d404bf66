//! The algorithms, one per file, as free functions over `(&Model, &mut Data)`.

pub mod aba;
pub mod aba_derivatives;
pub mod centroidal;
pub mod cholesky;
pub mod contact;
pub mod contact_derivatives;
pub mod coulomb_impact;
pub mod crba;
pub(crate) mod dense;
pub mod feet;
pub mod impact;
pub mod kinematics;
pub mod points;
pub mod rnea;
pub mod rnea_derivatives;
pub mod stand;
pub mod terms;
