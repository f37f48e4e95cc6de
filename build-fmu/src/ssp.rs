//! `GimbalSystem.ssp`: the plant and controller FMUs wired into the loop, as an SSP 1.0
//! archive (for fmpy, Ecos and other SSP importers) that also carries an
//! `OspSystemStructure.xml` (for libcosim's OSP configuration loader).
//!
//! Connections are made by name, as the interface contract promises ("names shared by two FMUs
//! mean the same signal"): every input of one component that is an output of the other is
//! connected to it; every other input becomes a system input connector of the same name, wired
//! to each component input of that name. The parameter sets hold the start values of the
//! variable tables, taken from the `fmu` crate linked into this tool.

use std::io;

use gimbal_fmu::{VariableSummary, VariantEntry};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;

/// SSP name of the system and of the archive.
pub const SYSTEM_NAME: &str = "GimbalSystem";
/// The parameter set every component binds.
pub const PARAMETER_SET: &str = "default";
/// The fixed step of the OSP configuration: the controller's sample period.
pub const BASE_STEP_SIZE: f64 = 0.005;

const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const NS_OSP: &str = "http://opensimulationplatform.com/MSMI/OSPSystemStructure";

/// One FMU inside the system.
pub struct Component {
    /// Instance name in the system, e.g. `plant`.
    pub name: &'static str,
    pub entry: &'static VariantEntry,
    pub variables: Vec<VariableSummary>,
}

impl Component {
    pub fn new(name: &'static str, entry: &'static VariantEntry) -> Self {
        Self {
            name,
            entry,
            variables: (entry.variables)(),
        }
    }

    /// `resources/<modelIdentifier>.fmu` inside the archive.
    pub fn source(&self) -> String {
        format!("resources/{}.fmu", self.entry.model_identifier)
    }

    /// `resources/<name>.ssv`: this component's default parameter values.
    pub fn parameter_file(&self) -> String {
        format!("resources/{}.ssv", self.name)
    }

    fn with(&self, causality: &str) -> impl Iterator<Item = &VariableSummary> {
        let causality = causality.to_owned();
        self.variables
            .iter()
            .filter(move |v| v.causality == causality)
    }

    fn output(&self, name: &str) -> Option<&VariableSummary> {
        self.with("output").find(|v| v.name == name)
    }
}

/// A connection `(start element, start connector, end element, end connector)`;
/// `None` as element is the system itself.
pub type Connection = (Option<&'static str>, String, Option<&'static str>, String);

/// The wiring by name, and the system input connectors (name, type) it needs.
pub fn wiring(components: &[Component]) -> (Vec<Connection>, Vec<(String, &'static str)>) {
    let mut connections = Vec::new();
    let mut system_inputs: Vec<(String, &'static str)> = Vec::new();
    for sink in components {
        for input in sink.with("input") {
            let source = components
                .iter()
                .find(|c| c.name != sink.name && c.output(input.name).is_some());
            match source {
                Some(source) => connections.push((
                    Some(source.name),
                    input.name.to_owned(),
                    Some(sink.name),
                    input.name.to_owned(),
                )),
                None => {
                    if !system_inputs.iter().any(|(n, _)| n == input.name) {
                        system_inputs.push((input.name.to_owned(), input.type_name));
                    }
                    connections.push((
                        None,
                        input.name.to_owned(),
                        Some(sink.name),
                        input.name.to_owned(),
                    ));
                }
            }
        }
    }
    (connections, system_inputs)
}

fn writer() -> Writer<Vec<u8>> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .expect("writing into a Vec");
    w
}

fn finish(w: Writer<Vec<u8>>) -> String {
    let mut xml = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    xml.push('\n');
    xml
}

fn fmt_real(x: f64) -> String {
    gimbal_fmu::xml::fmt_real(x)
}

/// The SSC type element of a connector, e.g. `<ssc:Real/>`. No units: SSP would need them
/// declared again in a Units element, and the FMUs' modelDescription already carries them.
fn connector_type(w: &mut Writer<Vec<u8>>, type_name: &str) -> io::Result<()> {
    w.create_element(format!("ssc:{type_name}")).write_empty()?;
    Ok(())
}

/// `SystemStructure.ssd` (SSP 1.0).
pub fn system_structure(components: &[Component]) -> String {
    let (connections, system_inputs) = wiring(components);
    let mut w = writer();
    w.create_element("ssd:SystemStructureDescription")
        .with_attributes([
            ("xmlns:ssc", NS_SSC),
            ("xmlns:ssd", NS_SSD),
            ("xmlns:ssv", NS_SSV),
            ("version", "1.0"),
            ("name", SYSTEM_NAME),
        ])
        .write_inner_content(|w| {
            w.create_element("ssd:System")
                .with_attribute(("name", SYSTEM_NAME))
                .with_attribute((
                    "description",
                    "Gimbal plant and rate controller in closed loop, connected by name",
                ))
                .write_inner_content(|w| {
                    w.create_element("ssd:Connectors")
                        .write_inner_content(|w| {
                            for (name, type_name) in &system_inputs {
                                w.create_element("ssd:Connector")
                                    .with_attributes([("name", name.as_str()), ("kind", "input")])
                                    .write_inner_content(|w| connector_type(w, type_name))?;
                            }
                            Ok(())
                        })?;
                    w.create_element("ssd:Elements").write_inner_content(|w| {
                        for c in components {
                            let source = c.source();
                            w.create_element("ssd:Component")
                                .with_attributes([
                                    ("name", c.name),
                                    ("type", "application/x-fmu-sharedlibrary"),
                                    ("source", source.as_str()),
                                ])
                                .write_inner_content(|w| {
                                    w.create_element("ssd:Connectors").write_inner_content(
                                        |w| {
                                            for v in c
                                                .variables
                                                .iter()
                                                .filter(|v| v.causality != "local")
                                            {
                                                w.create_element("ssd:Connector")
                                                    .with_attributes([
                                                        ("name", v.name),
                                                        ("kind", v.causality),
                                                    ])
                                                    .write_inner_content(|w| {
                                                        connector_type(w, v.type_name)
                                                    })?;
                                            }
                                            Ok(())
                                        },
                                    )?;
                                    let file = c.parameter_file();
                                    w.create_element("ssd:ParameterBindings")
                                        .write_inner_content(|w| {
                                            w.create_element("ssd:ParameterBinding")
                                                .with_attributes([
                                                    ("type", "application/x-ssp-parameter-set"),
                                                    ("source", file.as_str()),
                                                ])
                                                .write_empty()?;
                                            Ok(())
                                        })?;
                                    Ok(())
                                })?;
                        }
                        Ok(())
                    })?;
                    w.create_element("ssd:Connections")
                        .write_inner_content(|w| {
                            for (start_element, start, end_element, end) in &connections {
                                let mut attrs: Vec<(&str, &str)> = Vec::new();
                                if let Some(e) = start_element {
                                    attrs.push(("startElement", e));
                                }
                                attrs.push(("startConnector", start));
                                if let Some(e) = end_element {
                                    attrs.push(("endElement", e));
                                }
                                attrs.push(("endConnector", end));
                                w.create_element("ssd:Connection")
                                    .with_attributes(attrs)
                                    .write_empty()?;
                            }
                            Ok(())
                        })?;
                    Ok(())
                })?;
            w.create_element("ssd:DefaultExperiment")
                .with_attributes([("startTime", "0"), ("stopTime", "10")])
                .write_empty()?;
            Ok(())
        })
        .expect("writing into a Vec");
    finish(w)
}

/// The `.ssv` of one component: the start value of every parameter, names as in the FMU.
pub fn parameter_values(component: &Component) -> String {
    let mut w = writer();
    w.create_element("ssv:ParameterSet")
        .with_attributes([
            ("xmlns:ssc", NS_SSC),
            ("xmlns:ssv", NS_SSV),
            ("version", "1.0"),
            ("name", PARAMETER_SET),
        ])
        .write_inner_content(|w| {
            w.create_element("ssv:Parameters")
                .write_inner_content(|w| {
                    for v in component.with("parameter") {
                        let start = v.start.as_deref().expect("parameters have a start value");
                        w.create_element("ssv:Parameter")
                            .with_attribute(("name", v.name))
                            .write_inner_content(|w| {
                                w.create_element(format!("ssv:{}", v.type_name))
                                    .with_attribute(("value", start))
                                    .write_empty()?;
                                Ok(())
                            })?;
                    }
                    Ok(())
                })?;
            Ok(())
        })
        .expect("writing into a Vec");
    finish(w)
}

/// `OspSystemStructure.xml` for libcosim: the same simulators and connections (libcosim's
/// configuration has no system connectors: the importer sets those inputs on the components).
pub fn osp_system_structure(components: &[Component]) -> String {
    let (connections, _) = wiring(components);
    let mut w = writer();
    w.create_element("OspSystemStructure")
        .with_attributes([("xmlns", NS_OSP), ("version", "0.1")])
        .write_inner_content(|w| {
            w.create_element("StartTime")
                .write_text_content(quick_xml::events::BytesText::new("0.0"))?;
            w.create_element("BaseStepSize")
                .write_text_content(quick_xml::events::BytesText::new(&fmt_real(BASE_STEP_SIZE)))?;
            w.create_element("Algorithm")
                .write_text_content(quick_xml::events::BytesText::new("fixedStep"))?;
            w.create_element("Simulators").write_inner_content(|w| {
                for c in components {
                    let source = c.source();
                    w.create_element("Simulator")
                        .with_attributes([
                            ("name", c.name),
                            ("source", source.as_str()),
                            ("stepSize", &fmt_real(BASE_STEP_SIZE)),
                        ])
                        .write_empty()?;
                }
                Ok(())
            })?;
            w.create_element("Connections").write_inner_content(|w| {
                for (start_element, start, end_element, end) in &connections {
                    let (Some(from), Some(to)) = (start_element, end_element) else {
                        continue;
                    };
                    w.create_element("VariableConnection")
                        .write_inner_content(|w| {
                            w.create_element("Variable")
                                .with_attributes([("simulator", *from), ("name", start.as_str())])
                                .write_empty()?;
                            w.create_element("Variable")
                                .with_attributes([("simulator", *to), ("name", end.as_str())])
                                .write_empty()?;
                            Ok(())
                        })?;
                }
                Ok(())
            })?;
            Ok(())
        })
        .expect("writing into a Vec");
    finish(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gimbal_fmu::variants::VARIANTS;

    fn components() -> Vec<Component> {
        let find = |id: &str| VARIANTS.iter().find(|e| e.model_identifier == id).unwrap();
        vec![
            Component::new("plant", find("GimbalPlant")),
            Component::new("controller", find("GimbalController")),
        ]
    }

    #[test]
    fn wires_the_loop_by_name() {
        let (connections, inputs) = wiring(&components());
        let has = |from: Option<&str>, name: &str, to: &str| {
            connections
                .iter()
                .any(|(f, s, t, e)| *f == from && s == name && *t == Some(to) && e == name)
        };
        for u in ["u_az", "u_el"] {
            assert!(has(Some("controller"), u, "plant"), "{u}");
        }
        for y in ["omega_az", "omega_el", "psi", "theta"] {
            assert!(has(Some("plant"), y, "controller"), "{y}");
        }
        for a in ["a_B_x", "a_B_y", "a_B_z"] {
            assert!(has(None, a, "plant") && has(None, a, "controller"), "{a}");
        }
        for w in ["w_B_x", "w_B_y", "w_B_z"] {
            assert!(has(None, w, "plant"), "{w}");
        }
        let names: Vec<&str> = inputs.iter().map(|(n, _)| n.as_str()).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        let mut want = vec![
            "a_B_x",
            "a_B_y",
            "a_B_z",
            "w_B_x",
            "w_B_y",
            "w_B_z",
            "omega_az_ref",
            "omega_el_ref",
        ];
        want.sort_unstable();
        assert_eq!(sorted, want);
        assert_eq!(connections.len(), 2 + 4 + 3 * 2 + 3 + 2);
    }

    #[test]
    fn parameter_sets_hold_the_table_start_values() {
        let c = components();
        let ssv = parameter_values(&c[1]);
        assert!(ssv.contains(r#"<ssv:Parameter name="T_sample">"#), "{ssv}");
        assert!(ssv.contains(r#"<ssv:Real value="0.005"/>"#), "{ssv}");
        assert!(
            ssv.contains(r#"<ssv:Integer value="1"/>"#)
                || ssv.contains(r#"<ssv:Integer value="0"/>"#),
            "{ssv}"
        );
        let plant = parameter_values(&c[0]);
        assert!(
            plant.contains(r#"<ssv:Parameter name="az_J">"#)
                && plant.contains(r#"<ssv:Real value="0.08""#),
            "{plant}"
        );
    }

    #[test]
    fn osp_configuration_connects_components_only() {
        let osp = osp_system_structure(&components());
        assert!(
            osp.contains(
                r#"<Simulator name="plant" source="resources/GimbalPlant.fmu" stepSize="0.005"/>"#
            ),
            "{osp}"
        );
        assert_eq!(osp.matches("<VariableConnection>").count(), 6);
        assert!(osp.contains("<BaseStepSize>0.005</BaseStepSize>"));
    }
}
