//! Training the capability module. The core never depends on this module: it
//! reads the weights that training writes.

pub mod backup;
pub mod from_bags;
pub mod imitation;
pub mod supervised;
pub mod vin;
