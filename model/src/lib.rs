//! Physics, sampled control and unbalance identification of an inertially stabilized Az-El
//! double gimbal with LuGre friction and accelerometer feedforward, after the paper
//! "Vibration rejection for inertially stabilized double gimbal platform using acceleration
//! feedforward". Pure Rust: no FFI, no I/O.
//!
//! The modules depend only downward. In reading order, each with the modules it uses (its
//! unit tests may use any module; `fmu/tests/module_graph.rs` checks this list against the
//! code and fails on an edge that points up or sideways):
//!
//! ```text
//! params          []                                   Table I: axis, LuGre, unbalance parameters
//! state           []                                   the plant state vector, its index, the voltages
//! carrier         []                                   the carrier's motion: acceleration and rate of the base
//! clock           []                                   sample instants t_k = t_0 + k T as integers
//! signals         [carrier]                            references and the paper's chirp vibration
//! integrator      []                                   ROS4 Rosenbrock ODE solver with error control
//! identification  []                                   least squares for the unbalance (eq 17)
//! kinematics      [params]                             frames and the unbalance torques (eqs 4-7)
//! line_of_sight   []                                   where the line of sight points, its inertial rates
//! mount           [carrier kinematics]                 the base's motion from the aircraft's: lever arm, orientation
//! pointing        [kinematics mount params]            the outer loop: the boresight in N, the commanded direction, rate references
//! friction        [params]                             LuGre friction (eqs 10-12)
//! rigid_body      [kinematics params]                  the two-body gimbal's coupling terms (Newton-Euler)
//! end_stops       [params]                             the elevation's end stops: contact modes and torque
//! power           [params state]                       the power bus: the drives' clip, P = u i, P_bus, E_bus exactly
//! armature        [friction integrator params state]   the armature's exact transient over a step
//! stage_matrix    [integrator state]                   the Rosenbrock stage matrix of the plant, factored
//! plant           [armature carrier end_stops friction integrator kinematics params power rigid_body stage_matrix state]   the double gimbal (eqs 8-9)
//! sensors         []                                   gyros, accelerometers, encoders: bandwidth, noise, bias
//! design          [params]                             the PI gains and their design from the loop's response
//! adaptive        [design kinematics params]           the feedforward coefficients' estimator
//! controller      [adaptive design kinematics params pointing power sensors]   the sampled PI + feedforward (eqs 17-21)
//! closed_loop     [carrier clock controller integrator kinematics line_of_sight params plant pointing sensors state]   plant and controller, sampled exactly
//! scenario        [adaptive carrier closed_loop controller design integrator params plant sensors signals]   the paper's runs
//! ```

// Units are written in brackets, "[s]", "[rad/s]": rustdoc would take them for links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod adaptive;
pub mod armature;
pub mod carrier;
pub mod clock;
pub mod closed_loop;
pub mod controller;
pub mod design;
pub mod end_stops;
pub mod friction;
pub mod identification;
pub mod integrator;
pub mod kinematics;
pub mod line_of_sight;
pub mod mount;
pub mod params;
pub mod plant;
pub mod pointing;
pub mod power;
pub mod rigid_body;
pub mod scenario;
pub mod sensors;
pub mod signals;
pub mod stage_matrix;
pub mod state;
