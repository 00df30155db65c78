//! Neighbour search: which particle pairs overlap.

pub mod cell_list;
pub use cell_list::CellList;
