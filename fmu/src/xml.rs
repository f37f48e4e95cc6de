//! modelDescription.xml and documentation/index.html, generated from a variant's variable
//! table alone, plus the table's validation against the FMI 2.0 rules.

use std::collections::HashSet;
use std::io;

use quick_xml::escape::escape;
use quick_xml::events::{BytesDecl, Event};
use quick_xml::writer::ElementWriter;
use quick_xml::Writer;
use sha2::{Digest, Sha256};

use crate::logging::Category;
pub use crate::text::fmt_real;
use crate::text::{range_text, type_name};
use crate::units;
use crate::variant::{Accessor, Causality, Initial, Variability, Variable, Variant};

pub(crate) const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The modelDescription's `author`, `copyright` and `license` (FMI 2.0 section 2.2.1, FMI 3.0
/// section 2.4.1), from the Cargo package metadata, as LICENSE-MIT and LICENSE-APACHE state them.
pub(crate) const LEGAL: [(&str, &str); 3] = [
    ("author", env!("CARGO_PKG_AUTHORS")),
    (
        "copyright",
        concat!("Copyright (c) 2026 ", env!("CARGO_PKG_AUTHORS")),
    ),
    (
        "license",
        concat!(
            env!("CARGO_PKG_LICENSE"),
            " (documentation/licenses/license.txt)"
        ),
    ),
];

/// `initial` as FMI defines it when the attribute is absent (spec 2.2.7); `None` for inputs.
pub fn effective_initial<V>(var: &Variable<V>) -> Option<Initial> {
    var.initial.or(match var.causality {
        Causality::Parameter => Some(Initial::Exact),
        Causality::Input => None,
        Causality::Output | Causality::Local => Some(Initial::Calculated),
    })
}

/// The start value attribute, for inputs and variables with initial exact or approx.
pub(crate) fn start_text<V: Variant>(var: &Variable<V>, default: &V) -> Option<String> {
    let has_start = var.causality == Causality::Input
        || matches!(
            effective_initial(var),
            Some(Initial::Exact | Initial::Approx)
        );
    has_start.then(|| match &var.access {
        Accessor::Real { get, .. } => fmt_real(get(default)),
        Accessor::Integer { get, .. } => get(default).to_string(),
        Accessor::Boolean { get, .. } => get(default).to_string(),
    })
}

pub(crate) fn bound_text<V>(var: &Variable<V>, bound: Option<f64>) -> Option<String> {
    bound.map(|x| match var.access {
        Accessor::Integer { .. } => format!("{}", x as i64),
        _ => fmt_real(x),
    })
}

pub(crate) fn lower<T: std::fmt::Debug>(x: T) -> String {
    let text = format!("{x:?}");
    let mut chars = text.chars();
    chars
        .next()
        .map(|c| c.to_ascii_lowercase().to_string() + chars.as_str())
        .unwrap_or_default()
}

/// `dependencies` and `dependenciesKind` of a ModelStructure unknown that depends on the
/// variables `knowns`: their 1-based indices in ascending order, each "dependent".
fn dependency_attrs<V>(vars: &[Variable<V>], knowns: &[&str]) -> [(&'static str, String); 2] {
    let mut deps: Vec<usize> = knowns
        .iter()
        .map(|n| index_of(vars, n).expect("validated: a known"))
        .collect();
    deps.sort_unstable();
    let text: Vec<String> = deps.iter().map(usize::to_string).collect();
    [
        ("dependencies", text.join(" ")),
        ("dependenciesKind", vec!["dependent"; deps.len()].join(" ")),
    ]
}

/// 1-based position in ModelVariables of the variable called `name`.
fn index_of<V>(vars: &[Variable<V>], name: &str) -> Option<usize> {
    vars.iter().position(|v| v.name == name).map(|i| i + 1)
}

pub(crate) fn element<'a>(
    w: &'a mut Writer<Vec<u8>>,
    name: &'a str,
    attrs: &[(&str, String)],
) -> ElementWriter<'a, Vec<u8>> {
    w.create_element(name)
        .with_attributes(attrs.iter().map(|(k, v)| (*k, v.as_str())))
}

/// The units used by `vars`, in [`units::UNITS`] order.
pub(crate) fn used_units<V>(vars: &[Variable<V>]) -> Vec<&'static units::Unit> {
    let used: HashSet<&str> = vars.iter().filter_map(|v| v.unit).collect();
    for name in &used {
        assert!(
            units::lookup(name).is_some(),
            "unit '{name}' is not in units::UNITS (run xml::validate)"
        );
    }
    units::UNITS
        .iter()
        .filter(|u| used.contains(u.name))
        .collect()
}

fn write_model_description<V: Variant>(w: &mut Writer<Vec<u8>>, guid: &str) -> io::Result<()> {
    let vars = V::variables();
    let default = V::default();
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let root = [
        ("fmiVersion", "2.0".to_owned()),
        ("modelName", V::MODEL_IDENTIFIER.to_owned()),
        ("guid", guid.to_owned()),
        ("description", V::DESCRIPTION.to_owned()),
        ("generationTool", format!("gimbal-fmu {VERSION}")),
        ("version", VERSION.to_owned()),
        ("variableNamingConvention", "flat".to_owned()),
        (
            "numberOfEventIndicators",
            V::EVENT_INDICATORS.len().to_string(),
        ),
    ];
    let root: Vec<_> = root
        .into_iter()
        .chain(LEGAL.map(|(k, v)| (k, v.to_owned())))
        .collect();
    element(w, "fmiModelDescription", &root).write_inner_content(|w| {
        let cs = [
            ("modelIdentifier", V::MODEL_IDENTIFIER),
            ("needsExecutionTool", "false"),
            ("canHandleVariableCommunicationStepSize", "true"),
            (
                "canInterpolateInputs",
                if V::CAN_INTERPOLATE_INPUTS {
                    "true"
                } else {
                    "false"
                },
            ),
            ("maxOutputDerivativeOrder", "0"),
            ("canRunAsynchronuously", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canGetAndSetFMUstate", "true"),
            ("canSerializeFMUstate", "true"),
            ("providesDirectionalDerivative", "false"),
        ];
        if V::MODEL_EXCHANGE {
            // The sampled FMUs report a sample passed from fmi2CompletedIntegratorStep.
            let not_needed = if V::TIME_EVENTS { "false" } else { "true" };
            let me = [
                ("modelIdentifier", V::MODEL_IDENTIFIER),
                ("needsExecutionTool", "false"),
                ("completedIntegratorStepNotNeeded", not_needed),
                ("canBeInstantiatedOnlyOncePerProcess", "false"),
                ("canNotUseMemoryManagementFunctions", "true"),
                ("canGetAndSetFMUstate", "true"),
                ("canSerializeFMUstate", "true"),
                ("providesDirectionalDerivative", "true"),
            ];
            w.create_element("ModelExchange")
                .with_attributes(me)
                .write_empty()?;
        }
        w.create_element("CoSimulation")
            .with_attributes(cs)
            .write_empty()?;

        write_units_categories_experiment::<V>(w)?;

        w.create_element("ModelVariables")
            .write_inner_content(|w| {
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
                    element(w, "ScalarVariable", &attrs).write_inner_content(|w| {
                        let mut attrs = Vec::new();
                        if let Some(start) = start_text(var, &default) {
                            attrs.push(("start", start));
                        }
                        attrs.extend(bound_text(var, var.min).map(|t| ("min", t)));
                        attrs.extend(bound_text(var, var.max).map(|t| ("max", t)));
                        attrs.extend(var.unit.map(|u| ("unit", u.to_owned())));
                        if let Some(state) = state_of::<V>(var.name) {
                            let index = index_of(vars, state).expect("validated: a state");
                            attrs.push(("derivative", index.to_string()));
                        }
                        element(w, type_name(&var.access), &attrs).write_empty()?;
                        Ok(())
                    })?;
                }
                Ok(())
            })?;

        w.create_element("ModelStructure")
            .write_inner_content(|w| {
                let outputs: Vec<(usize, &Variable<V>)> = vars
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.causality == Causality::Output)
                    .map(|(i, v)| (i + 1, v))
                    .collect();
                if !outputs.is_empty() {
                    w.create_element("Outputs").write_inner_content(|w| {
                        for &(index, var) in &outputs {
                            let mut attrs = vec![("index", index.to_string())];
                            // Model Exchange: states and inputs; else the direct feedthrough.
                            let knowns = V::dependencies(var.name)
                                .or_else(|| var.depends_on.map(<[_]>::to_vec));
                            if let Some(knowns) = knowns {
                                attrs.extend(dependency_attrs(vars, &knowns));
                            }
                            element(w, "Unknown", &attrs).write_empty()?;
                        }
                        Ok(())
                    })?;
                }
                let derivatives: Vec<usize> = V::CONTINUOUS_STATES
                    .iter()
                    .map(|(_, der)| index_of(vars, der).expect("validated: a derivative"))
                    .collect();
                if !derivatives.is_empty() {
                    w.create_element("Derivatives").write_inner_content(|w| {
                        for (&index, (_, der)) in derivatives.iter().zip(V::CONTINUOUS_STATES) {
                            let mut attrs = vec![("index", index.to_string())];
                            if let Some(knowns) = V::dependencies(der) {
                                attrs.extend(dependency_attrs(vars, &knowns));
                            }
                            element(w, "Unknown", &attrs).write_empty()?;
                        }
                        Ok(())
                    })?;
                }
                // Outputs, and (Model Exchange) states and derivatives, computed at initialization.
                let states = V::CONTINUOUS_STATES
                    .iter()
                    .map(|(x, _)| index_of(vars, x).expect("validated: a state"));
                let mut initial: Vec<usize> = outputs
                    .iter()
                    .map(|&(i, _)| i)
                    .chain(states)
                    .chain(derivatives.iter().copied())
                    .filter(|&i| {
                        matches!(
                            effective_initial(&vars[i - 1]),
                            Some(Initial::Approx | Initial::Calculated)
                        )
                    })
                    .collect();
                initial.sort_unstable();
                // Their knowns at initialization: the parameters (all listed: their start
                // values and the importer's settings enter), and the inputs the variant names.
                let parameters: Vec<&str> = vars
                    .iter()
                    .filter(|v| v.causality == Causality::Parameter)
                    .map(|v| v.name)
                    .collect();
                if !initial.is_empty() {
                    w.create_element("InitialUnknowns")
                        .write_inner_content(|w| {
                            for index in initial {
                                let mut attrs = vec![("index", index.to_string())];
                                let name = vars[index - 1].name;
                                if let Some(inputs) = V::initial_dependencies(name) {
                                    let knowns = [&parameters[..], &inputs].concat();
                                    attrs.extend(dependency_attrs(vars, &knowns));
                                }
                                element(w, "Unknown", &attrs).write_empty()?;
                            }
                            Ok(())
                        })?;
                }
                Ok(())
            })?;
        Ok(())
    })?;
    Ok(())
}

/// UnitDefinitions, LogCategories and DefaultExperiment: the same elements in FMI 2.0 and 3.0
/// (`crate::xml3` writes them too).
pub(crate) fn write_units_categories_experiment<V: Variant>(
    w: &mut Writer<Vec<u8>>,
) -> io::Result<()> {
    let units = used_units(V::variables());
    if !units.is_empty() {
        w.create_element("UnitDefinitions")
            .write_inner_content(|w| {
                for unit in units {
                    element(w, "Unit", &[("name", unit.name.to_owned())]).write_inner_content(
                        |w| {
                            let mut attrs: Vec<(&str, String)> =
                                unit.exponents().map(|(k, e)| (k, e.to_string())).collect();
                            if unit.factor != 1.0 {
                                attrs.push(("factor", fmt_real(unit.factor)));
                            }
                            element(w, "BaseUnit", &attrs).write_empty()?;
                            Ok(())
                        },
                    )?;
                }
                Ok(())
            })?;
    }

    w.create_element("LogCategories").write_inner_content(|w| {
        for c in Category::ALL {
            let attrs = [
                ("name", c.name().to_string_lossy().into_owned()),
                ("description", c.description().to_owned()),
            ];
            element(w, "Category", &attrs).write_empty()?;
        }
        Ok(())
    })?;

    let e = V::DEFAULT_EXPERIMENT;
    let attrs = [
        ("startTime", fmt_real(e.start_time)),
        ("stopTime", fmt_real(e.stop_time)),
        ("tolerance", fmt_real(e.tolerance)),
        ("stepSize", fmt_real(e.step_size)),
    ];
    element(w, "DefaultExperiment", &attrs).write_empty()?;
    Ok(())
}

/// The state whose derivative is the variable `name`, if it is one.
pub(crate) fn state_of<V: Variant>(name: &str) -> Option<&'static str> {
    V::CONTINUOUS_STATES
        .iter()
        .find(|(_, der)| *der == name)
        .map(|(x, _)| *x)
}

fn generate<V: Variant>(guid: &str) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write_model_description::<V>(&mut w, guid).expect("writing into a Vec cannot fail");
    let mut xml = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    xml.push('\n');
    xml
}

/// An element of an XML document: its name and its attributes, in document order.
pub type Element = (String, Vec<(String, String)>);

/// Every element of `xml` (start and empty tags) in document order, or what is wrong with it.
pub fn elements(xml: &str) -> Result<Vec<Element>, String> {
    use quick_xml::XmlVersion;
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut out = Vec::new();
    loop {
        match reader
            .read_event()
            .map_err(|e| format!("not well-formed XML: {e}"))?
        {
            Event::Start(e) | Event::Empty(e) => {
                let mut attrs = Vec::new();
                for a in e.attributes() {
                    let a = a.map_err(|e| format!("a malformed attribute: {e}"))?;
                    let value = a
                        .normalized_value(XmlVersion::Implicit1_0)
                        .map_err(|e| format!("a malformed attribute value: {e}"))?;
                    attrs.push((a.key.into_inner().to_owned(), value.into_owned()));
                }
                out.push((e.name().into_inner().to_owned(), attrs));
            }
            Event::Eof => return Ok(out),
            _ => {}
        }
    }
}

/// A GUID derived from `text`: SHA-256 formatted as a version-8 UUID in braces.
pub fn guid_of(text: &str) -> String {
    let mut b: [u8; 16] = Sha256::digest(text.as_bytes())[..16]
        .try_into()
        .expect("16 bytes");
    b[6] = (b[6] & 0x0f) | 0x80;
    b[8] = (b[8] & 0x3f) | 0x80;
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..]
    )
}

/// `(guid, modelDescription.xml)`: the GUID hashes the XML written with an empty GUID.
pub(crate) fn model_description_and_guid<V: Variant>() -> (String, String) {
    let guid = guid_of(&generate::<V>(""));
    let xml = generate::<V>(&guid);
    (guid, xml)
}

/// Largest value reference a variable table may use: the layer finds variables by indexing a
/// table with it.
pub const MAX_VALUE_REFERENCE: u32 = 65_535;

/// Every violation of the FMI 2.0 rules (and of this layer's) in `V`'s table.
pub fn validate<V: Variant>() -> Result<(), Vec<String>> {
    use Causality as C;
    use Variability as Va;
    let vars = V::variables();
    let default = V::default();
    let mut errors = Vec::new();
    let mut names = HashSet::new();
    let mut vrs = HashSet::new();
    for var in vars {
        let name = var.name;
        let mut err = |m: String| errors.push(format!("'{name}': {m}"));
        if name.is_empty() || name.trim() != name || name.chars().any(char::is_control) {
            err(
                "the name must be non-empty, without control characters or surrounding spaces"
                    .into(),
            );
        }
        if !names.insert(name) {
            err("duplicate name".into());
        }
        if !vrs.insert(var.value_reference) {
            err(format!("duplicate value reference {}", var.value_reference));
        }
        if var.value_reference > MAX_VALUE_REFERENCE {
            err(format!(
                "value reference {} is above {MAX_VALUE_REFERENCE}: value references index a table",
                var.value_reference
            ));
        }
        let legal_variability = match var.causality {
            C::Parameter => matches!(var.variability, Va::Fixed | Va::Tunable),
            C::Input | C::Output => matches!(var.variability, Va::Discrete | Va::Continuous),
            C::Local => true,
        };
        if !legal_variability {
            err(format!(
                "causality {:?} with variability {:?} is illegal (FMI 2.0 table 2.2.7)",
                var.causality, var.variability
            ));
        }
        let legal_initial = match (var.causality, var.variability, var.initial) {
            (_, _, None) => true,
            (C::Parameter, _, Some(i)) => i == Initial::Exact,
            (C::Input, _, Some(_)) => false,
            (C::Output, _, Some(_)) => true,
            (C::Local, Va::Fixed | Va::Tunable, Some(i)) => i != Initial::Exact,
            (C::Local, _, Some(_)) => true,
        };
        if !legal_initial {
            err(format!(
                "initial {:?} is illegal for causality {:?}, variability {:?}",
                var.initial, var.causality, var.variability
            ));
        }
        let is_real = matches!(var.access, Accessor::Real { .. });
        if !is_real && var.variability == Va::Continuous {
            err("only Real variables can be continuous".into());
        }
        let has_setter = match &var.access {
            Accessor::Real { set, .. } => set.is_some(),
            Accessor::Integer { set, .. } => set.is_some(),
            Accessor::Boolean { set, .. } => set.is_some(),
        };
        if has_setter != matches!(var.causality, C::Parameter | C::Input) {
            err("parameters and inputs need a setter, outputs and locals must not have one".into());
        }
        match var.unit {
            Some(_) if !is_real => err("only Real variables have a unit".into()),
            Some(unit) if units::lookup(unit).is_none() => {
                err(format!("unit '{unit}' is not defined in units::UNITS"))
            }
            None if is_real => err("a Real needs a unit (\"1\" if it is dimensionless)".into()),
            _ => {}
        }
        if matches!(var.access, Accessor::Boolean { .. })
            && (var.min.is_some() || var.max.is_some())
        {
            err("a Boolean has no min/max".into());
        }
        for bound in [var.min, var.max].into_iter().flatten() {
            let integral = bound.fract() == 0.0
                && (f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&bound);
            if !bound.is_finite() || (matches!(var.access, Accessor::Integer { .. }) && !integral) {
                err(format!(
                    "bound {bound} must be finite (and a 32-bit integer for Integer variables)"
                ));
            }
        }
        if let (Some(min), Some(max)) = (var.min, var.max) {
            if min > max {
                err(format!("min {min} > max {max}"));
            }
        }
        if start_text(var, &default).is_some() {
            let start = match &var.access {
                Accessor::Real { get, .. } => Some(get(&default)),
                Accessor::Integer { get, .. } => Some(f64::from(get(&default))),
                Accessor::Boolean { .. } => None,
            };
            if let Some(x) = start {
                if !x.is_finite()
                    || var.min.is_some_and(|m| x < m)
                    || var.max.is_some_and(|m| x > m)
                {
                    err(format!(
                        "start value {x} is not finite or outside {}",
                        range_text(var.min, var.max)
                    ));
                }
            }
        }
        match (var.causality, var.depends_on) {
            (C::Output, Some(inputs)) => {
                for input in inputs {
                    if !vars
                        .iter()
                        .any(|v| v.name == *input && v.causality == C::Input)
                    {
                        err(format!("depends_on names '{input}', which is not an input"));
                    }
                }
                if inputs.iter().collect::<HashSet<_>>().len() != inputs.len() {
                    err("depends_on lists an input twice".into());
                }
            }
            (C::Output, None) | (_, None) => {}
            (_, Some(_)) => err("only outputs have depends_on".into()),
        }
    }
    // Model Exchange dependencies name states and inputs only, and agree with the outputs'
    // direct feedthrough.
    let is_state = |n: &str| V::CONTINUOUS_STATES.iter().any(|(x, _)| *x == n);
    let is_input = |n: &str| vars.iter().any(|v| v.name == n && v.causality == C::Input);
    for var in vars {
        let Some(knowns) = V::dependencies(var.name) else {
            continue;
        };
        let name = var.name;
        for k in &knowns {
            if !is_state(k) && !is_input(k) {
                errors.push(format!(
                    "'{name}': dependency '{k}' is neither a continuous state nor an input"
                ));
            }
        }
        let inputs: HashSet<&str> = knowns.iter().copied().filter(|k| is_input(k)).collect();
        // A discrete output lists what its sample reads in Event Mode, a superset of its
        // feedthrough at a communication point.
        let discrete = var.variability == Variability::Discrete;
        if let Some(feedthrough) = var.depends_on {
            let feedthrough: HashSet<&str> = feedthrough.iter().copied().collect();
            let agree = if discrete {
                feedthrough.is_subset(&inputs)
            } else {
                inputs == feedthrough
            };
            if !agree {
                errors.push(format!("'{name}': the Model Exchange dependencies on inputs {inputs:?} differ from depends_on {feedthrough:?}"));
            }
        }
    }
    for var in vars {
        for k in V::initial_dependencies(var.name).unwrap_or_default() {
            if !is_input(k) {
                errors.push(format!(
                    "'{}': initial dependency '{k}' is not an input",
                    var.name
                ));
            }
        }
    }
    for (x, der) in V::CONTINUOUS_STATES {
        for (name, what) in [(x, "state"), (der, "derivative")] {
            let ok = vars.iter().any(|v| {
                v.name == *name
                    && matches!(v.access, Accessor::Real { .. })
                    && v.variability == Va::Continuous
                    && v.causality == C::Local
            });
            if !ok {
                errors.push(format!(
                    "continuous {what} '{name}' must be a local continuous Real variable"
                ));
            }
        }
    }
    for name in V::EVENT_INDICATORS {
        let ok = vars.iter().any(|v| {
            v.name == *name
                && matches!(v.access, Accessor::Real { .. })
                && v.variability == Va::Continuous
                && matches!(v.causality, C::Local | C::Output)
        });
        if !ok {
            errors.push(format!(
                "event indicator '{name}' must be a continuous Real variable, local or output (FMI 3.0 section 2.4.8)"
            ));
        }
    }
    let e = V::DEFAULT_EXPERIMENT;
    if !(e.start_time.is_finite()
        && e.stop_time > e.start_time
        && e.tolerance > 0.0
        && e.step_size > 0.0)
    {
        errors.push(format!(
            "the default experiment {e:?} needs start < stop and positive tolerance and step"
        ));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// documentation/index.html: the variant's own text, its variables, its log categories, and
/// the GUID of the model description it belongs to.
pub fn documentation_html<V: Variant>(guid: &str) -> String {
    let default = V::default();
    let id = V::MODEL_IDENTIFIER;
    let mut rows = String::new();
    for var in V::variables() {
        let cells = [
            var.name.to_owned(),
            lower(var.causality),
            lower(var.variability),
            type_name(&var.access).to_owned(),
            start_text(var, &default).unwrap_or_default(),
            bound_text(var, var.min).unwrap_or_default(),
            bound_text(var, var.max).unwrap_or_default(),
            var.unit.unwrap_or_default().to_owned(),
            var.description.to_owned(),
        ];
        rows += "<tr>";
        for (i, cell) in cells.iter().enumerate() {
            let cell = escape(cell.as_str());
            rows += &if i == 0 {
                format!("<td><code>{cell}</code></td>")
            } else {
                format!("<td>{cell}</td>")
            };
        }
        rows += "</tr>\n";
    }
    let categories: String = Category::ALL
        .iter()
        .map(|c| {
            format!(
                "<li><code>{}</code>: {}</li>\n",
                c.name().to_string_lossy(),
                escape(c.description())
            )
        })
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{id}</title>
<style>
body {{ font-family: sans-serif; max-width: 70em; margin: 2em auto; line-height: 1.4; }}
table {{ border-collapse: collapse; }}
th, td {{ border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }}
th {{ background: #eee; }}
</style>
</head>
<body>
<h1>{id}</h1>
<p>{description}</p>
{fragment}
<h2>Variables</h2>
<table>
<thead><tr><th>Name</th><th>Causality</th><th>Variability</th><th>Type</th><th>Start</th><th>Min</th><th>Max</th><th>Unit</th><th>Description</th></tr></thead>
<tbody>
{rows}</tbody>
</table>
<h2>Log categories</h2>
<p>Enable them with <code>fmi2SetDebugLogging</code> (or <code>loggingOn</code> at instantiation); errors and discards are always reported.</p>
<ul>
{categories}</ul>
<h2>What is inside</h2>
<p>The bill of materials, CycloneDX 1.6 (the binaries with their SHA-256, every crate they link with its version, license and checksum): <a href="sbom.cdx.json">sbom.cdx.json</a>. The licenses of everything the binaries link: <a href="licenses/license.txt">licenses/license.txt</a>. <code>build-fmu verify</code> checks an FMU against both.</p>
<h2>Reference</h2>
<p>The model is based on the paper <cite>Vibration rejection for inertially stabilized double gimbal platform using acceleration feedforward</cite>.</p>
<p>FMI 2.0 Co-Simulation FMU generated by gimbal-fmu {VERSION}, GUID <code>{guid}</code>.</p>
</body>
</html>
"#,
        description = escape(V::DESCRIPTION),
        fragment = V::DOCUMENTATION_HTML,
    )
}
