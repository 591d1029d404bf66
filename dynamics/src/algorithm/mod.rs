//! The algorithms, one per file, as free functions over `(&Model, &mut Data)`.

pub mod aba;
pub mod centroidal;
pub mod cholesky;
pub mod contact;
pub mod crba;
pub mod feet;
pub mod impact;
pub mod kinematics;
pub mod rnea;
pub mod stand;
pub mod terms;
