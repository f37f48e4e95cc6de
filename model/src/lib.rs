//! Physics, control and identification of the double gimbal (work in progress).
