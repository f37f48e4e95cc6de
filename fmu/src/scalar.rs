//! The FMI scalar types (Real, Integer, Boolean) as one generic get/set path: how each maps to
//! its C type, its accessor in a variable row and its fmi2Get/Set function.

use crate::state_table::Func;
use crate::text::type_name;
use crate::variant::{Accessor, Variable};

pub type Getter<V, T> = fn(&V) -> T;
pub type Setter<V, T> = fn(&mut V, T);
pub type Access<V, T> = (Getter<V, T>, Option<Setter<V, T>>);

/// The FMI scalar types with a generic get/set path. `C` is the type in the C API.
pub trait Scalar: Copy + std::fmt::Debug {
    type C: Copy;
    const TYPE: &'static str;
    const GET: Func;
    const SET: Func;
    fn access<V>(a: &Accessor<V>) -> Option<Access<V, Self>>;
    fn from_c(c: Self::C) -> Self;
    fn to_c(self) -> Self::C;
    /// The value for finiteness and range checks (`None`: not a number).
    fn number(self) -> Option<f64>;
}

impl Scalar for f64 {
    type C = f64;
    const TYPE: &'static str = "Real";
    const GET: Func = Func::GetReal;
    const SET: Func = Func::SetReal;
    fn access<V>(a: &Accessor<V>) -> Option<Access<V, f64>> {
        match a {
            Accessor::Real { get, set } => Some((*get, *set)),
            _ => None,
        }
    }
    fn from_c(c: f64) -> f64 {
        c
    }
    fn to_c(self) -> f64 {
        self
    }
    fn number(self) -> Option<f64> {
        Some(self)
    }
}

impl Scalar for i32 {
    type C = i32;
    const TYPE: &'static str = "Integer";
    const GET: Func = Func::GetInteger;
    const SET: Func = Func::SetInteger;
    fn access<V>(a: &Accessor<V>) -> Option<Access<V, i32>> {
        match a {
            Accessor::Integer { get, set } => Some((*get, *set)),
            _ => None,
        }
    }
    fn from_c(c: i32) -> i32 {
        c
    }
    fn to_c(self) -> i32 {
        self
    }
    fn number(self) -> Option<f64> {
        Some(f64::from(self))
    }
}

impl Scalar for bool {
    type C = i32;
    const TYPE: &'static str = "Boolean";
    const GET: Func = Func::GetBoolean;
    const SET: Func = Func::SetBoolean;
    fn access<V>(a: &Accessor<V>) -> Option<Access<V, bool>> {
        match a {
            Accessor::Boolean { get, set } => Some((*get, *set)),
            _ => None,
        }
    }
    fn from_c(c: i32) -> bool {
        c != 0
    }
    fn to_c(self) -> i32 {
        i32::from(self)
    }
    fn number(self) -> Option<f64> {
        None
    }
}

/// The message for a value reference of another type than the call's.
pub fn type_mismatch<V>(vr: u32, var: &Variable<V>, want: &str) -> String {
    format!(
        "value reference {vr} is '{}', a {} variable, not a {want}",
        var.name,
        type_name(&var.access)
    )
}
