//! Trajectory tracking of a tracked vehicle (Zou, Angeles & Hassani 2018,
//! section 3.2, with the corrections of docs/model.md §2, §4 and §8).

pub mod actuation;
pub mod controller;
pub mod deficit;
pub mod friction;
pub mod law;
pub mod pacing;
pub mod reference;
