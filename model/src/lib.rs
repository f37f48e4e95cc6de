//! Physics, sampled control and unbalance identification of an inertially stabilized Az-El
//! double gimbal with LuGre friction and accelerometer feedforward, after the paper
//! "Vibration rejection for inertially stabilized double gimbal platform using acceleration
//! feedforward". Pure Rust: no FFI, no I/O.

// Units are written in brackets, "[s]", "[rad/s]": rustdoc would take them for links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod adaptive;
pub mod armature;
pub mod carrier;
pub mod clock;
pub mod closed_loop;
pub mod controller;
pub mod design;
pub mod friction;
pub mod identification;
pub mod integrator;
pub mod kinematics;
pub mod params;
pub mod plant;
pub mod scenario;
pub mod sensors;
pub mod signals;
pub mod stage_matrix;
