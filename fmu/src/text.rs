//! How the layer writes values and types into messages and XML.

use crate::variant::Accessor;

/// Shortest text that reads back as the same `f64`, in xs:double syntax.
pub fn fmt_real(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The type name of a variable's accessor.
pub fn type_name<V>(a: &Accessor<V>) -> &'static str {
    match a {
        Accessor::Real { .. } => "Real",
        Accessor::Integer { .. } => "Integer",
        Accessor::Boolean { .. } => "Boolean",
    }
}

/// `[min, max]` for messages, with open ends as `-inf`/`inf`.
pub fn range_text(min: Option<f64>, max: Option<f64>) -> String {
    let end = |x: Option<f64>, open: &str| x.map_or_else(|| open.to_owned(), fmt_real);
    format!("[{}, {}]", end(min, "-inf"), end(max, "inf"))
}
