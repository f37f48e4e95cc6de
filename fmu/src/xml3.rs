//! The FMI 3.0 modelDescription.xml of a variant, from the same variable table as the FMI 2.0
//! one (`crate::xml`): same names, value references, units, ranges, start values and
//! descriptions. What differs is only FMI 3.0's spelling: `instantiationToken`, typed
//! elements (`Float64`, `Int32`, `Boolean`) with the start value as an attribute, value
//! references instead of indices in `derivative` and ModelStructure, and the independent
//! variable `time` that FMI 3.0 requires.

use std::io;

use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;

use crate::text::type_name;
use crate::variant::{Causality, Initial, Variable, Variant};
use crate::xml::{
    bound_text, effective_initial, element, guid_of, lower, start_text, state_of,
    write_units_categories_experiment, LEGAL, VERSION,
};

/// Value reference of the independent variable `time`, which only the FMI 3.0 description
/// declares (no variable table uses 0: `fmu/tests/fmi3_api.rs` checks every variant's).
pub const TIME_VALUE_REFERENCE: u32 = 0;

/// The FMI 3.0 element of a table type.
pub fn fmi3_type(fmi2_type: &str) -> &'static str {
    match fmi2_type {
        "Real" => "Float64",
        "Integer" => "Int32",
        _ => "Boolean",
    }
}

fn value_reference_of<V>(vars: &[Variable<V>], name: &str) -> u32 {
    vars.iter()
        .find(|v| v.name == name)
        .map(|v| v.value_reference)
        .expect("validated: the name is in the table")
}

/// `dependencies` and `dependenciesKind` for the variables named `knowns`, by value reference
/// in table order (FMI 2.0 lists their indices in the same order).
fn dependency_attrs<V>(vars: &[Variable<V>], knowns: &[&str]) -> [(&'static str, String); 2] {
    let vrs: Vec<String> = vars
        .iter()
        .filter(|v| knowns.contains(&v.name))
        .map(|v| v.value_reference.to_string())
        .collect();
    [
        ("dependencies", vrs.join(" ")),
        ("dependenciesKind", vec!["dependent"; vrs.len()].join(" ")),
    ]
}

fn write<V: Variant>(w: &mut Writer<Vec<u8>>, token: &str) -> io::Result<()> {
    let vars = V::variables();
    let default = V::default();
    let me = V::MODEL_EXCHANGE;
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let root = [
        ("fmiVersion", "3.0".to_owned()),
        ("modelName", V::MODEL_IDENTIFIER.to_owned()),
        ("instantiationToken", token.to_owned()),
        ("description", V::DESCRIPTION.to_owned()),
        ("generationTool", format!("gimbal-fmu {VERSION}")),
        ("version", VERSION.to_owned()),
        ("variableNamingConvention", "flat".to_owned()),
    ];
    let root: Vec<_> = root
        .into_iter()
        .chain(LEGAL.map(|(k, v)| (k, v.to_owned())))
        .collect();
    element(w, "fmiModelDescription", &root).write_inner_content(|w| {
        let common = [
            ("modelIdentifier", V::MODEL_IDENTIFIER),
            ("needsExecutionTool", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canGetAndSetFMUState", "true"),
            ("canSerializeFMUState", "true"),
        ];
        if me {
            w.create_element("ModelExchange")
                .with_attributes(common)
                .with_attributes([
                    ("providesDirectionalDerivatives", "true"),
                    ("providesAdjointDerivatives", "true"),
                    (
                        "needsCompletedIntegratorStep",
                        if V::TIME_EVENTS { "true" } else { "false" },
                    ),
                ])
                .write_empty()?;
        }
        w.create_element("CoSimulation")
            .with_attributes(common)
            .with_attributes([
                ("providesDirectionalDerivatives", "false"),
                ("providesAdjointDerivatives", "false"),
                ("canHandleVariableCommunicationStepSize", "true"),
                ("maxOutputDerivativeOrder", "0"),
                ("providesIntermediateUpdate", "false"),
                ("mightReturnEarlyFromDoStep", "false"),
                ("canReturnEarlyAfterIntermediateUpdate", "false"),
                ("hasEventMode", "false"),
            ])
            .write_empty()?;

        write_units_categories_experiment::<V>(w)?;

        w.create_element("ModelVariables")
            .write_inner_content(|w| {
                let time = [
                    ("name", "time".to_owned()),
                    ("valueReference", TIME_VALUE_REFERENCE.to_string()),
                    ("description", "Simulation time".to_owned()),
                    ("causality", "independent".to_owned()),
                    ("variability", "continuous".to_owned()),
                ];
                element(w, "Float64", &time).write_empty()?;
                for var in vars {
                    let mut attrs = vec![
                        ("name", var.name.to_owned()),
                        ("valueReference", var.value_reference.to_string()),
                    ];
                    if !var.description.is_empty() {
                        attrs.push(("description", var.description.to_owned()));
                    }
                    attrs.push(("causality", lower(var.causality)));
                    attrs.push(("variability", lower(var.variability)));
                    if let Some(initial) = var.initial {
                        attrs.push(("initial", lower(initial)));
                    }
                    attrs.extend(start_text(var, &default).map(|s| ("start", s)));
                    attrs.extend(bound_text(var, var.min).map(|t| ("min", t)));
                    attrs.extend(bound_text(var, var.max).map(|t| ("max", t)));
                    attrs.extend(var.unit.map(|u| ("unit", u.to_owned())));
                    if let Some(state) = state_of::<V>(var.name) {
                        let vr = value_reference_of(vars, state);
                        attrs.push(("derivative", vr.to_string()));
                    }
                    element(w, fmi3_type(type_name(&var.access)), &attrs).write_empty()?;
                }
                Ok(())
            })?;

        w.create_element("ModelStructure")
            .write_inner_content(|w| {
                let outputs: Vec<&Variable<V>> = vars
                    .iter()
                    .filter(|v| v.causality == Causality::Output)
                    .collect();
                for var in &outputs {
                    let mut attrs = vec![("valueReference", var.value_reference.to_string())];
                    // Model Exchange: states and inputs; else the direct feedthrough.
                    let knowns =
                        V::dependencies(var.name).or_else(|| var.depends_on.map(<[_]>::to_vec));
                    if let Some(knowns) = knowns {
                        attrs.extend(dependency_attrs(vars, &knowns));
                    }
                    element(w, "Output", &attrs).write_empty()?;
                }
                for (_, der) in V::CONTINUOUS_STATES {
                    let vr = value_reference_of(vars, der);
                    let mut attrs = vec![("valueReference", vr.to_string())];
                    if let Some(knowns) = V::dependencies(der) {
                        attrs.extend(dependency_attrs(vars, &knowns));
                    }
                    element(w, "ContinuousStateDerivative", &attrs).write_empty()?;
                }
                // Outputs, and (Model Exchange) states and derivatives, computed at initialization:
                // the same set as the FMI 2.0 InitialUnknowns, in table order.
                let states: Vec<&str> = V::CONTINUOUS_STATES.iter().map(|(x, _)| *x).collect();
                let derivative_names: Vec<&str> =
                    V::CONTINUOUS_STATES.iter().map(|(_, d)| *d).collect();
                // Their knowns at initialization, as in FMI 2.0: every parameter and the inputs
                // the variant names.
                let parameters: Vec<&str> = vars
                    .iter()
                    .filter(|v| v.causality == Causality::Parameter)
                    .map(|v| v.name)
                    .collect();
                for var in vars {
                    let unknown = var.causality == Causality::Output
                        || states.contains(&var.name)
                        || derivative_names.contains(&var.name);
                    let computed = matches!(
                        effective_initial(var),
                        Some(Initial::Approx | Initial::Calculated)
                    );
                    if unknown && computed {
                        let mut attrs = vec![("valueReference", var.value_reference.to_string())];
                        if let Some(inputs) = V::initial_dependencies(var.name) {
                            let knowns = [&parameters[..], &inputs].concat();
                            attrs.extend(dependency_attrs(vars, &knowns));
                        }
                        element(w, "InitialUnknown", &attrs).write_empty()?;
                    }
                }
                for name in V::EVENT_INDICATORS {
                    let vr = value_reference_of(vars, name);
                    let mut attrs = vec![("valueReference", vr.to_string())];
                    if let Some(knowns) = V::dependencies(name) {
                        attrs.extend(dependency_attrs(vars, &knowns));
                    }
                    element(w, "EventIndicator", &attrs).write_empty()?;
                }
                Ok(())
            })?;
        Ok(())
    })?;
    Ok(())
}

fn generate<V: Variant>(token: &str) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write::<V>(&mut w, token).expect("writing into a Vec cannot fail");
    let mut xml = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    xml.push('\n');
    xml
}

/// `(instantiationToken, modelDescription.xml)` for FMI 3.0: the token hashes the XML written
/// with an empty token, as the FMI 2.0 GUID does (so the two differ).
pub(crate) fn model_description_and_token<V: Variant>() -> (String, String) {
    let token = guid_of(&generate::<V>(""));
    let xml = generate::<V>(&token);
    (token, xml)
}
