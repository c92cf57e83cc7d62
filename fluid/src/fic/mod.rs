//! The FIC-stabilized P1/P1 formulation (Sections 6–8): element matrices of Box 1 and their
//! assembly into the iteration matrices H_v (Eq. 28b) and H_p (Eq. 30b).

pub mod assembly;
pub mod element;
