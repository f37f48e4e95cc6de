//! Model Exchange for any variant with continuous states: the state and derivative rows of
//! its variable table, the known/unknown bookkeeping of fmi2GetDirectionalDerivative and the
//! ModelStructure taken from the sparsity of the same partial derivatives. A variant supplies
//! its [`Layout`] (names, units, value references, the Jacobians' column and row order, from
//! the model's named sizes) and its partial derivatives ([`StateSpace`]).

use super::rows::row;
use crate::variant::{Accessor, Causality, Variability, Variable, Variant};

/// The state space of a variant, in the model's order.
pub struct Layout {
    /// (state, derivative) variable names, in state-vector order.
    pub states: &'static [(&'static str, &'static str)],
    /// (unit of the state, unit of its derivative, description), per state.
    pub info: &'static [(&'static str, &'static str, &'static str)],
    /// Value references of the first state and of the first derivative (then one per state).
    pub state_vr: u32,
    pub derivative_vr: u32,
    /// The Real inputs, in the Jacobians' column order after the states.
    pub inputs: &'static [&'static str],
    /// The outputs that are rows of the output Jacobian, in row order.
    pub derived_outputs: &'static [&'static str],
    /// Outputs that are states: (output, state index).
    pub state_outputs: &'static [(&'static str, usize)],
}

impl Layout {
    /// The number of knowns: the states, then the inputs.
    fn knowns(&self) -> usize {
        self.states.len() + self.inputs.len()
    }

    /// The Jacobian column of a known: a state or a Real input.
    fn column(&self, name: &str) -> Option<usize> {
        let n = self.states.len();
        self.states
            .iter()
            .position(|(x, _)| *x == name)
            .or_else(|| self.inputs.iter().position(|i| *i == name).map(|i| n + i))
    }

    /// The name of Jacobian column `c`.
    fn column_name(&self, c: usize) -> &'static str {
        let n = self.states.len();
        if c < n {
            self.states[c].0
        } else {
            self.inputs[c - n]
        }
    }

    fn row(&self, name: &str) -> Option<Row> {
        if let Some(k) = self.states.iter().position(|(_, d)| *d == name) {
            return Some(Row::Derivative(k));
        }
        if let Some(k) = self.derived_outputs.iter().position(|o| *o == name) {
            return Some(Row::Output(k));
        }
        self.state_outputs
            .iter()
            .find(|(o, _)| *o == name)
            .map(|&(_, k)| Row::State(k))
    }
}

/// The partial derivatives of every unknown at one point, each row over the knowns
/// ([`Layout`]'s columns).
pub struct Jacobians {
    /// df/d[x, u], one row per state derivative.
    pub f: Vec<Vec<f64>>,
    /// One row per derived output.
    pub outputs: Vec<Vec<f64>>,
}

/// A Model Exchange unknown: a state derivative is row k of df/d[x, u]; an output that is a
/// state k is the unit row e_k; a derived output is row k of the output Jacobian; a discrete
/// output (a sampled voltage, held between events) is constant in Continuous-Time Mode, its
/// row zero.
enum Row {
    Derivative(usize),
    State(usize),
    Output(usize),
    Discrete,
}

impl Jacobians {
    fn row(&self, row: &Row, knowns: usize) -> Vec<f64> {
        match *row {
            Row::Derivative(k) => self.f[k].clone(),
            Row::Output(k) => self.outputs[k].clone(),
            Row::State(k) => (0..knowns)
                .map(|c| if c == k { 1.0 } else { 0.0 })
                .collect(),
            Row::Discrete => vec![0.0; knowns],
        }
    }
}

/// A variant with continuous states and exact partial derivatives.
pub trait StateSpace: Variant {
    const LAYOUT: Layout;
    /// State `k` and its derivative at the current time, state and inputs.
    fn state(&self, k: usize) -> f64;
    fn derivative(&self, k: usize) -> f64;
    /// The partial derivatives at the current point.
    fn jacobians(&self) -> Jacobians;
    /// The variant at a generic point `k` (every parameter, state and input away from the
    /// special values where a term vanishes), where ModelStructure is read off.
    fn generic_point(k: usize) -> Self;
    /// The states and inputs a sample reads (Event Mode): the dependencies of the discrete
    /// outputs, whose rows are zero in Continuous-Time Mode.
    fn sample_reads() -> Vec<&'static str> {
        Vec::new()
    }
}

fn state_k<V: StateSpace, const K: usize>(m: &V) -> f64 {
    m.state(K)
}

fn derivative_k<V: StateSpace, const K: usize>(m: &V) -> f64 {
    m.derivative(K)
}

/// The most states a variant may have here (one getter per state, by const generic).
const MAX_STATES: usize = 16;

/// The state and derivative rows of the variable table (Model Exchange locals).
pub fn rows<V: StateSpace>() -> Vec<Variable<V>> {
    macro_rules! getters {
        ($f:ident: $($k:literal)*) => { [$($f::<V, $k>),*] };
    }
    let states: [fn(&V) -> f64; MAX_STATES] =
        getters!(state_k: 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
    let derivatives: [fn(&V) -> f64; MAX_STATES] =
        getters!(derivative_k: 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
    let layout = V::LAYOUT;
    assert!(
        layout.states.len() <= MAX_STATES,
        "more states than getters"
    );
    let mut rows = Vec::new();
    for (k, (&(x, der), &(unit, der_unit, what))) in
        layout.states.iter().zip(layout.info).enumerate()
    {
        let d_state: &'static str =
            Box::leak(format!("Continuous state (Model Exchange): {what}").into_boxed_str());
        let d_der: &'static str = Box::leak(format!("Time derivative of {x}").into_boxed_str());
        let n = k as u32;
        rows.push(row!(V; local x, layout.state_vr + n, unit, get states[k], d_state));
        rows.push(
            row!(V; local der, layout.derivative_vr + n, der_unit, get derivatives[k], d_der),
        );
    }
    rows
}

/// ModelStructure of Model Exchange: for every output and state derivative, the states and
/// inputs it depends on. It is the sparsity of the same Jacobians fmi2GetDirectionalDerivative
/// evaluates, taken as the union of their nonzeros at generic points. A discrete output (held
/// between samples, its row zero in Continuous-Time Mode) depends on what its sample reads in
/// Event Mode ([`StateSpace::sample_reads`]): FMI 2.0 defines dependencies in Continuous-Time
/// and Event Mode. The state derivatives depend on the held voltages, which are not knowns.
pub fn structure<V: StateSpace>(
    variables: &[Variable<V>],
) -> Vec<(&'static str, Vec<&'static str>)> {
    let layout = V::LAYOUT;
    let unknowns: Vec<&'static str> = variables
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.name)
        .chain(layout.states.iter().map(|(_, d)| *d))
        .collect();
    let points: Vec<Jacobians> = (0..4).map(|k| V::generic_point(k).jacobians()).collect();
    let knowns = layout.knowns();
    unknowns
        .into_iter()
        .map(|u| {
            let row = row_of(&layout, variables, u).unwrap_or_else(|| {
                panic!("output '{u}' has no row in the Jacobians: give it its partial derivatives (a derived output row, or a state) before declaring it, or Model Exchange's fmi2GetDirectionalDerivative would fail for it")
            });
            if let Row::Discrete = row {
                let reads = V::sample_reads();
                // The Jacobian's columns a sample reads, then the inputs it reads that are no
                // column (an Integer input: no directional derivative, still a dependency).
                let columns = (0..knowns).map(|c| layout.column_name(c));
                let others = reads.iter().copied().filter(|n| {
                    layout.column(n).is_none()
                        && variables.iter().any(|v| v.name == *n && v.causality == Causality::Input)
                });
                let deps = columns.filter(|n| reads.contains(n)).chain(others).collect();
                return (u, deps);
            }
            let rows: Vec<Vec<f64>> = points.iter().map(|j| j.row(&row, knowns)).collect();
            let deps = (0..knowns)
                .filter(|&c| rows.iter().any(|r| r[c] != 0.0))
                .map(|c| layout.column_name(c))
                .collect();
            (u, deps)
        })
        .collect()
}

/// `fmi2GetDirectionalDerivative`: `dv_unknown = J dv_known` over `variables` by value
/// reference.
pub fn directional_derivative<V: StateSpace>(
    m: &V,
    variables: &[Variable<V>],
    unknowns: &[u32],
    knowns: &[u32],
    dv_known: &[f64],
    dv_unknown: &mut [f64],
) -> Result<(), String> {
    let layout = V::LAYOUT;
    let name = |vr: u32| {
        variables
            .iter()
            .find(|v| v.value_reference == vr)
            .map(|v| v.name)
            .ok_or_else(|| format!("unknown value reference {vr}"))
    };
    let columns = knowns
        .iter()
        .map(|&vr| {
            let n = name(vr)?;
            layout.column(n).ok_or_else(|| format!("'{n}' (value reference {vr}) is not a state or a Real input: it cannot be a known"))
        })
        .collect::<Result<Vec<usize>, String>>()?;
    let rows = unknowns
        .iter()
        .map(|&vr| {
            let n = name(vr)?;
            row_of(&layout, variables, n).ok_or_else(|| {
                format!("'{n}' (value reference {vr}) is not an output or a state derivative: it cannot be an unknown")
            })
        })
        .collect::<Result<Vec<Row>, String>>()?;
    let j = m.jacobians();
    let n = layout.knowns();
    for (out, row) in dv_unknown.iter_mut().zip(&rows) {
        let r = j.row(row, n);
        *out = columns
            .iter()
            .zip(dv_known)
            .map(|(&c, &dv)| r[c] * dv)
            .sum();
    }
    Ok(())
}

/// `fmi2GetDirectionalDerivative` of a variant without continuous states whose outputs are all
/// discrete (the controller): held between the samples, each row is zero in Continuous-Time
/// Mode. The knowns must be Real inputs, the unknowns discrete outputs, as for [`directional_derivative`].
pub fn discrete_directional_derivative<V>(
    variables: &[Variable<V>],
    unknowns: &[u32],
    knowns: &[u32],
    dv_unknown: &mut [f64],
) -> Result<(), String> {
    let find = |vr: u32| {
        variables
            .iter()
            .find(|v| v.value_reference == vr)
            .ok_or_else(|| format!("unknown value reference {vr}"))
    };
    for &vr in knowns {
        let v = find(vr)?;
        if v.causality != Causality::Input || !matches!(v.access, Accessor::Real { .. }) {
            return Err(format!(
                "'{}' (value reference {vr}) is not a Real input: it cannot be a known",
                v.name
            ));
        }
    }
    for &vr in unknowns {
        let v = find(vr)?;
        if v.causality != Causality::Output || v.variability != Variability::Discrete {
            return Err(format!(
                "'{}' (value reference {vr}) is not an output: it cannot be an unknown",
                v.name
            ));
        }
    }
    dv_unknown.fill(0.0);
    Ok(())
}

/// The row of the unknown `name`: a discrete output's is zero, the rest are the layout's.
fn row_of<V>(layout: &Layout, variables: &[Variable<V>], name: &str) -> Option<Row> {
    let discrete = variables.iter().any(|v| {
        v.name == name && v.causality == Causality::Output && v.variability == Variability::Discrete
    });
    if discrete {
        Some(Row::Discrete)
    } else {
        layout.row(name)
    }
}

/// Model Exchange `dependencies` of `unknown` from a [`structure`].
pub fn dependencies(
    structure: &[(&'static str, Vec<&'static str>)],
    unknown: &str,
) -> Option<Vec<&'static str>> {
    structure
        .iter()
        .find(|(u, _)| *u == unknown)
        .map(|(_, d)| d.clone())
}
