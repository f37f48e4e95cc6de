//! `GimbalSystem.ssp`: the plant and controller FMUs wired into the loop, as an SSP 1.0
//! archive (for fmpy, Ecos, OMSimulator and other SSP importers) that also carries an
//! `OspSystemStructure.xml` (for libcosim's OSP configuration loader).
//!
//! Connections are made by name, as the interface contract promises ("names shared by two FMUs
//! mean the same signal"): every input of one component that is an output of the other is
//! connected to it. The archive holds two systems (SSP 1.0 variants, one `.ssd` each):
//!
//! - `SystemStructure.ssd`, the default ([`Boundary::Components`]): no system connectors. The
//!   remaining inputs (the carrier's `a_B_*`, `w_B_*`, the aircraft's `ac_*`, `mount_f_*` and
//!   the rate references) are left open and not listed, so every master keeps the FMUs' start
//!   values, the carrier at rest with gravity (`a_B_z` = 9.81 m/s2), and drives them by
//!   component and name (`plant.a_B_z`). This is the system Ecos can run (it resolves no
//!   connection that starts or ends at the system) and the one the OSP file describes.
//! - `GimbalSystemAircraft.ssd` ([`Boundary::Aircraft`]): the aircraft's motion, the mount's
//!   vibration, the navigation solution, the target and the pointing command are the system's
//!   own input connectors, each wired to every component that reads it, the line of sight and
//!   the pointing error the system's outputs, and an extra parameter set puts
//!   both components in aircraft mode (`carrier_frame` = 1).
//!
//! The parameter sets hold the start values of the variable tables, taken from the `fmu`
//! crate linked into this tool.
//!
//! Both root systems carry OMSimulator's vendor annotation (a fixed-step master at the
//! controller's sample period), without which OMSimulator cannot tell the system's type, and
//! its annotation of the default experiment, without which it reports deprecated content.

use std::io;

use gimbal_fmu::{VariableSummary, VariantEntry};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;

/// The system's components, (instance name, modelIdentifier): the loop's plant and controller.
pub const COMPONENTS: [(&str, &str); 2] =
    [("plant", "GimbalPlant"), ("controller", "GimbalController")];
/// SSP name of the system and of the archive.
pub const SYSTEM_NAME: &str = "GimbalSystem";
/// The parameter set every component binds.
pub const PARAMETER_SET: &str = "default";
/// The parameter set the aircraft system binds after the default one, and its values: the
/// components read the aircraft's motion.
pub const AIRCRAFT_PARAMETER_SET: &str = "aircraft";
pub const AIRCRAFT_PARAMETERS: [(&str, &str, &str); 1] = [("carrier_frame", "Integer", "1")];
/// The aircraft system's inputs, by prefix: the flight model's specific force, rates and
/// angular acceleration at its reference point (`ac_f_*`, `ac_w_*`, `ac_dw_*`), the
/// structure's vibration at the mount (`mount_f_*`), the navigation solution (`nav_*`), the
/// target (`target_*`) and the mission system's pointing command.
pub const AIRCRAFT_INPUT_PREFIXES: [&str; 7] = [
    "ac_",
    "mount_f_",
    "nav_",
    "target_",
    "pointing_mode",
    "psi_cmd",
    "theta_cmd",
];
/// The aircraft system's outputs, by prefix: the line of sight (in the body axes and in N) and
/// its inertial rates, the pointing error and the target's range.
pub const LINE_OF_SIGHT_PREFIXES: [&str; 4] = ["los_", "omega_los_", "point_error", "target_range"];
/// The fixed step of the OSP configuration: the controller's sample period.
pub const BASE_STEP_SIZE: f64 = 0.005;

const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const NS_OSP: &str = "http://opensimulationplatform.com/MSMI/OSPSystemStructure";

/// What a system offers at its own boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Nothing: every open input is set on its component by name.
    Components,
    /// The aircraft: [`AIRCRAFT_INPUT_PREFIXES`] in, [`LINE_OF_SIGHT_PREFIXES`] out, the
    /// components in aircraft mode.
    Aircraft,
}

impl Boundary {
    /// The archive's systems, the default first.
    pub const ALL: [Boundary; 2] = [Boundary::Components, Boundary::Aircraft];

    /// The system's file in the archive; its SSD name is the file's stem, as OMSimulator names
    /// a variant by its file.
    pub fn file(self) -> &'static str {
        match self {
            Boundary::Components => "SystemStructure.ssd",
            Boundary::Aircraft => "GimbalSystemAircraft.ssd",
        }
    }

    fn ssd_name(self) -> &'static str {
        match self {
            Boundary::Components => SYSTEM_NAME,
            Boundary::Aircraft => "GimbalSystemAircraft",
        }
    }
}

/// The aircraft system's own connectors and their connections: each input (name, SSC type)
/// with the components that read it, each output with the component that writes it.
pub struct AircraftConnectors {
    pub inputs: Vec<(&'static str, &'static str, Vec<&'static str>)>,
    pub outputs: Vec<(&'static str, &'static str, &'static str)>,
}

/// The open inputs named by [`AIRCRAFT_INPUT_PREFIXES`] and the outputs named by
/// [`LINE_OF_SIGHT_PREFIXES`], in the components' variable order.
pub fn aircraft_connectors(components: &[Component]) -> AircraftConnectors {
    let (_, open) = wiring(components);
    let named = |prefixes: &[&str], name: &str| prefixes.iter().any(|p| name.starts_with(p));
    let mut inputs: Vec<(&'static str, &'static str, Vec<&'static str>)> = Vec::new();
    let mut outputs = Vec::new();
    for c in components {
        for v in &c.variables {
            if v.causality == "input"
                && open.contains(&(c.name, v.name))
                && named(&AIRCRAFT_INPUT_PREFIXES, v.name)
            {
                match inputs.iter_mut().find(|(n, _, _)| *n == v.name) {
                    Some((_, _, readers)) => readers.push(c.name),
                    None => inputs.push((v.name, v.type_name, vec![c.name])),
                }
            }
            if v.causality == "output" && named(&LINE_OF_SIGHT_PREFIXES, v.name) {
                outputs.push((v.name, v.type_name, c.name));
            }
        }
    }
    AircraftConnectors { inputs, outputs }
}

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

/// A connection `(start component, connector, end component)`: connections are by name, so
/// both ends carry the same connector name.
pub type Connection = (&'static str, &'static str, &'static str);

/// The wiring by name, and the inputs left open (component, name): those that no other
/// component provides.
pub fn wiring(components: &[Component]) -> (Vec<Connection>, Vec<(&'static str, &'static str)>) {
    let mut connections = Vec::new();
    let mut open = Vec::new();
    for sink in components {
        for input in sink.with("input") {
            let source = components
                .iter()
                .find(|c| c.name != sink.name && c.output(input.name).is_some());
            match source {
                Some(source) => connections.push((source.name, input.name, sink.name)),
                None => open.push((sink.name, input.name)),
            }
        }
    }
    (connections, open)
}

/// OMSimulator's namespace for its `org.openmodelica` annotations.
pub const NS_OMS: &str =
    "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";

/// An element's name and attributes.
type Tag<'a> = (&'a str, &'a [(&'a str, &'a str)]);

/// `<outer[0]><outer[1]>...<leaf/>...</outer[1]></outer[0]>`: each element holds only the next.
fn nested(w: &mut Writer<Vec<u8>>, outer: &[Tag], leaf: Tag) -> io::Result<()> {
    match outer.split_first() {
        None => {
            w.create_element(leaf.0)
                .with_attributes(leaf.1.iter().copied())
                .write_empty()?;
        }
        Some(((name, attrs), rest)) => {
            w.create_element(*name)
                .with_attributes(attrs.iter().copied())
                .write_inner_content(|w| nested(w, rest, leaf))?;
        }
    }
    Ok(())
}

/// OMSimulator's vendor annotation of a system (the last child of `ssd:System`): a
/// fixed-step master ("oms-ma") at `step_size`. OMSimulator reads the system's type only from
/// here; without it, importing the SSP fails with `[NewSystem] internal error`.
fn omsimulator_annotation(w: &mut Writer<Vec<u8>>, step_size: f64) -> io::Result<()> {
    let step = fmt_real(step_size);
    nested(
        w,
        &[
            ("ssd:Annotations", &[]),
            ("ssc:Annotation", &[("type", "org.openmodelica")]),
            ("oms:Annotations", &[]),
            ("oms:SimulationInformation", &[]),
        ],
        (
            "oms:FixedStepMaster",
            &[("description", "oms-ma"), ("stepSize", &step)],
        ),
    )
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

/// OMSimulator's annotation of the default experiment, as its SSD export writes it (the only
/// child of `ssd:DefaultExperiment`): its own defaults, the result file `<model>_res.mat`,
/// every step logged (`loggingInterval` 0), a buffer of 10 steps. The archive has no signal
/// filter file, so the annotation names none (OMSimulator then records every signal).
/// Without it OMSimulator reads the experiment as the old format and reports it deprecated.
fn omsimulator_default_experiment(w: &mut Writer<Vec<u8>>, model: &str) -> io::Result<()> {
    let result_file = format!("{model}_res.mat");
    nested(
        w,
        &[
            ("ssd:Annotations", &[]),
            ("ssc:Annotation", &[("type", "org.openmodelica")]),
            ("oms:Annotations", &[]),
        ],
        (
            "oms:SimulationInformation",
            &[
                ("resultFile", &result_file),
                ("loggingInterval", "0.000000"),
                ("bufferSize", "10"),
            ],
        ),
    )
}

/// One `ssd:Connector` with its SSC type.
fn connector(w: &mut Writer<Vec<u8>>, name: &str, kind: &str, type_name: &str) -> io::Result<()> {
    w.create_element("ssd:Connector")
        .with_attributes([("name", name), ("kind", kind)])
        .write_inner_content(|w| connector_type(w, type_name))?;
    Ok(())
}

/// One `ssd:Connection`; an end without an element is the system's own connector.
fn connection(
    w: &mut Writer<Vec<u8>>,
    from: Option<&str>,
    name: &str,
    to: Option<&str>,
) -> io::Result<()> {
    let mut e = w.create_element("ssd:Connection");
    if let Some(from) = from {
        e = e.with_attribute(("startElement", from));
    }
    e = e.with_attribute(("startConnector", name));
    if let Some(to) = to {
        e = e.with_attribute(("endElement", to));
    }
    e.with_attribute(("endConnector", name)).write_empty()?;
    Ok(())
}

/// A system's SSD (SSP 1.0): `SystemStructure.ssd` or its aircraft variant.
pub fn system_structure(components: &[Component], boundary: Boundary) -> String {
    let (connections, open) = wiring(components);
    let aircraft = match boundary {
        Boundary::Components => AircraftConnectors {
            inputs: Vec::new(),
            outputs: Vec::new(),
        },
        Boundary::Aircraft => aircraft_connectors(components),
    };
    let system_input = |c: &Component, name: &str| {
        aircraft
            .inputs
            .iter()
            .any(|(n, _, readers)| *n == name && readers.contains(&c.name))
    };
    let listed = |c: &Component, v: &VariableSummary| {
        v.causality != "local" && (!open.contains(&(c.name, v.name)) || system_input(c, v.name))
    };
    let still_open: Vec<String> = open
        .iter()
        .filter(|(c, n)| {
            !aircraft
                .inputs
                .iter()
                .any(|(i, _, r)| i == n && r.contains(c))
        })
        .map(|(c, n)| format!("{c}.{n}"))
        .collect();
    let description = match boundary {
        Boundary::Components => format!(
            "Gimbal plant and rate controller in closed loop, connected by name. Open inputs, \
             at the FMUs' start values (carrier at rest with gravity) unless a master sets \
             them: {}",
            still_open.join(", ")
        ),
        Boundary::Aircraft => format!(
            "Gimbal plant and rate controller in closed loop under an aircraft \
             (carrier_frame = 1): the system's inputs are the aircraft's motion at its \
             reference point in body axes and the vibration at the mount, its outputs the \
             line of sight. Open inputs, at the FMUs' start values unless a master sets them: \
             {}",
            still_open.join(", ")
        ),
    };
    let parameter_files = |c: &Component| {
        let mut files = vec![c.parameter_file()];
        if boundary == Boundary::Aircraft {
            files.push(aircraft_parameter_file());
        }
        files
    };
    let mut w = writer();
    w.create_element("ssd:SystemStructureDescription")
        .with_attributes([
            ("xmlns:ssc", NS_SSC),
            ("xmlns:ssd", NS_SSD),
            ("xmlns:ssv", NS_SSV),
            ("xmlns:oms", NS_OMS),
            ("version", "1.0"),
            ("name", boundary.ssd_name()),
        ])
        .write_inner_content(|w| {
            w.create_element("ssd:System")
                .with_attribute(("name", SYSTEM_NAME))
                .with_attribute(("description", description.as_str()))
                .write_inner_content(|w| {
                    if boundary == Boundary::Aircraft {
                        w.create_element("ssd:Connectors")
                            .write_inner_content(|w| {
                                for (name, type_name, _) in &aircraft.inputs {
                                    connector(w, name, "input", type_name)?;
                                }
                                for (name, type_name, _) in &aircraft.outputs {
                                    connector(w, name, "output", type_name)?;
                                }
                                Ok(())
                            })?;
                    }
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
                                            for v in c.variables.iter().filter(|v| listed(c, v)) {
                                                connector(w, v.name, v.causality, v.type_name)?;
                                            }
                                            Ok(())
                                        },
                                    )?;
                                    w.create_element("ssd:ParameterBindings")
                                        .write_inner_content(|w| {
                                            for file in parameter_files(c) {
                                                w.create_element("ssd:ParameterBinding")
                                                    .with_attributes([
                                                        ("type", "application/x-ssp-parameter-set"),
                                                        ("source", file.as_str()),
                                                    ])
                                                    .write_empty()?;
                                            }
                                            Ok(())
                                        })?;
                                    Ok(())
                                })?;
                        }
                        Ok(())
                    })?;
                    w.create_element("ssd:Connections")
                        .write_inner_content(|w| {
                            for (name, _, readers) in &aircraft.inputs {
                                for reader in readers {
                                    connection(w, None, name, Some(reader))?;
                                }
                            }
                            for (from, name, to) in &connections {
                                connection(w, Some(from), name, Some(to))?;
                            }
                            for (name, _, writer) in &aircraft.outputs {
                                connection(w, Some(writer), name, None)?;
                            }
                            Ok(())
                        })?;
                    omsimulator_annotation(w, BASE_STEP_SIZE)
                })?;
            w.create_element("ssd:DefaultExperiment")
                .with_attributes([("startTime", "0"), ("stopTime", "10")])
                .write_inner_content(|w| omsimulator_default_experiment(w, boundary.ssd_name()))?;
            Ok(())
        })
        .expect("writing into a Vec");
    finish(w)
}

/// `resources/aircraft.ssv`: the aircraft system's second parameter set.
pub fn aircraft_parameter_file() -> String {
    format!("resources/{AIRCRAFT_PARAMETER_SET}.ssv")
}

/// An `.ssv` parameter set: (name, SSV type, value) each.
fn parameter_set(name: &str, parameters: &[(&str, &str, &str)]) -> String {
    let mut w = writer();
    w.create_element("ssv:ParameterSet")
        .with_attributes([
            ("xmlns:ssc", NS_SSC),
            ("xmlns:ssv", NS_SSV),
            ("version", "1.0"),
            ("name", name),
        ])
        .write_inner_content(|w| {
            w.create_element("ssv:Parameters")
                .write_inner_content(|w| {
                    for (name, type_name, value) in parameters {
                        w.create_element("ssv:Parameter")
                            .with_attribute(("name", *name))
                            .write_inner_content(|w| {
                                w.create_element(format!("ssv:{type_name}"))
                                    .with_attribute(("value", *value))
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

/// The `.ssv` of one component: the start value of every parameter, names as in the FMU.
pub fn parameter_values(component: &Component) -> String {
    let parameters: Vec<(&str, &str, &str)> = component
        .with("parameter")
        .map(|v| {
            let start = v.start.as_deref().expect("parameters have a start value");
            (v.name, v.type_name, start)
        })
        .collect();
    parameter_set(PARAMETER_SET, &parameters)
}

/// `resources/aircraft.ssv`: [`AIRCRAFT_PARAMETERS`], which both components have.
pub fn aircraft_parameter_values() -> String {
    parameter_set(AIRCRAFT_PARAMETER_SET, &AIRCRAFT_PARAMETERS)
}

/// `OspSystemStructure.xml` for libcosim: the same simulators and connections; the open
/// inputs keep their start values unless the importer sets them on the components.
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
                for (from, name, to) in &connections {
                    w.create_element("VariableConnection")
                        .write_inner_content(|w| {
                            w.create_element("Variable")
                                .with_attributes([("simulator", *from), ("name", *name)])
                                .write_empty()?;
                            w.create_element("Variable")
                                .with_attributes([("simulator", *to), ("name", *name)])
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
        let (connections, open) = wiring(&components());
        for u in ["u_az", "u_el"] {
            assert!(connections.contains(&("controller", u, "plant")), "{u}");
        }
        // The gyros and encoders, and the payload's cross-elevation gyro (gyro_placement 1).
        for y in ["omega_az", "omega_el", "psi", "theta", "omega_los_xel"] {
            assert!(connections.contains(&("plant", y, "controller")), "{y}");
        }
        assert_eq!(connections.len(), 2 + 5);
        let mut want = vec![];
        for a in ["a_B_x", "a_B_y", "a_B_z"] {
            want.push(("plant", a));
            want.push(("controller", a));
        }
        // The base's rate: the plant's, and the controller's pointing loop's.
        for w in ["w_B_x", "w_B_y", "w_B_z"] {
            want.push(("plant", w));
            want.push(("controller", w));
        }
        // The navigation's attitude (both), the rest of the navigation, the target and the
        // pointing command (the controller).
        for n in ["nav_roll", "nav_pitch", "nav_yaw"] {
            want.push(("plant", n));
            want.push(("controller", n));
        }
        for p in ["nav_pos_", "nav_vel_", "target_", "target_vel_"] {
            for axis in ["n", "e", "d"] {
                let name: &'static str = Box::leak(format!("{p}{axis}").into_boxed_str());
                want.push(("controller", name));
            }
        }
        for n in ["pointing_mode", "psi_cmd", "theta_cmd"] {
            want.push(("controller", n));
        }
        // The aircraft's motion (read in carrier_frame 1), an input of both.
        for axis in ["x", "y", "z"] {
            for a in ["ac_f_", "ac_w_", "ac_dw_", "mount_f_"] {
                let name: &'static str = Box::leak(format!("{a}{axis}").into_boxed_str());
                want.push(("plant", name));
                want.push(("controller", name));
            }
        }
        want.push(("controller", "omega_az_ref"));
        want.push(("controller", "omega_el_ref"));
        // The bus feeds the controller's saturation and the plant's amplifiers.
        want.push(("plant", "u_bus"));
        want.push(("controller", "u_bus"));
        let mut open = open;
        open.sort_unstable();
        want.sort_unstable();
        assert_eq!(open, want);
    }

    type Attributes = Vec<(String, String)>;

    /// Every element of `xml` in document order: its path from the root and its attributes.
    fn elements(xml: &str) -> Vec<(Vec<String>, Attributes)> {
        use quick_xml::events::Event;
        use quick_xml::XmlVersion;
        let mut reader = quick_xml::Reader::from_str(xml);
        let mut path: Vec<String> = Vec::new();
        let mut out = Vec::new();
        loop {
            let (e, empty) = match reader.read_event().expect("well-formed XML") {
                Event::Start(e) => (e, false),
                Event::Empty(e) => (e, true),
                Event::End(_) => {
                    path.pop();
                    continue;
                }
                Event::Eof => break,
                _ => continue,
            };
            path.push(e.name().as_ref().to_owned());
            let attrs = e
                .attributes()
                .map(|a| {
                    let a = a.unwrap();
                    let key = a.key.as_ref().to_owned();
                    (
                        key,
                        a.normalized_value(XmlVersion::Implicit1_0)
                            .unwrap()
                            .into_owned(),
                    )
                })
                .collect();
            out.push((path.clone(), attrs));
            if empty {
                path.pop();
            }
        }
        out
    }

    /// The names of the children of the first element named `parent`, in order.
    fn children(xml: &str, parent: &str) -> Vec<String> {
        let all = elements(xml);
        let (at, _) = all
            .iter()
            .find(|(p, _)| p.last().map(String::as_str) == Some(parent))
            .unwrap_or_else(|| panic!("no {parent} in {xml}"));
        all.iter()
            .filter(|(p, _)| p.len() == at.len() + 1 && p.starts_with(at))
            .map(|(p, _)| p.last().unwrap().clone())
            .collect()
    }

    /// The attributes of the first element at `path`.
    fn find(xml: &str, path: &[&str]) -> Attributes {
        elements(xml)
            .into_iter()
            .find(|(p, _)| p.iter().map(String::as_str).eq(path.iter().copied()))
            .unwrap_or_else(|| panic!("no element at {path:?} in {xml}"))
            .1
    }

    fn attr<'a>(attrs: &'a Attributes, key: &str) -> Option<&'a str> {
        attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    #[test]
    fn root_system_carries_the_omsimulator_annotation() {
        let ssd = system_structure(&components(), Boundary::Components);
        assert!(
            ssd.contains(&format!(r#"xmlns:oms="{NS_OMS}""#)),
            "the oms prefix is declared on the root: {ssd}"
        );
        // OMSimulator's format (its own SSD export and test suite): the annotation is the last
        // child of the root ssd:System, as SSP 1.0's schema orders a system's children.
        let root_children: Vec<String> = children(&ssd, "ssd:System");
        assert_eq!(
            root_children,
            ["ssd:Elements", "ssd:Connections", "ssd:Annotations"],
            "{ssd}"
        );
        let master = find(
            &ssd,
            &[
                "ssd:SystemStructureDescription",
                "ssd:System",
                "ssd:Annotations",
                "ssc:Annotation",
                "oms:Annotations",
                "oms:SimulationInformation",
                "oms:FixedStepMaster",
            ],
        );
        let annotation = find(
            &ssd,
            &[
                "ssd:SystemStructureDescription",
                "ssd:System",
                "ssd:Annotations",
                "ssc:Annotation",
            ],
        );
        assert_eq!(attr(&annotation, "type"), Some("org.openmodelica"));
        assert_eq!(attr(&master, "description"), Some("oms-ma"));
        let step: f64 = attr(&master, "stepSize").unwrap().parse().unwrap();
        assert_eq!(step, BASE_STEP_SIZE);
        let t_sample = components()[1]
            .variables
            .iter()
            .find(|v| v.name == "T_sample")
            .and_then(|v| v.start.as_deref()?.parse::<f64>().ok());
        assert_eq!(
            Some(step),
            t_sample,
            "the master steps at the controller's sample period"
        );
    }

    #[test]
    fn open_inputs_are_not_connectors_and_nothing_starts_at_the_system() {
        let ssd = system_structure(&components(), Boundary::Components);
        assert!(
            children(&ssd, "ssd:System")
                .iter()
                .all(|c| c != "ssd:Connectors"),
            "no system connectors: {ssd}"
        );
        for tag in ssd.split("<ssd:Connection ").skip(1) {
            assert!(
                tag.contains("startElement=") && tag.contains("endElement="),
                "{tag}"
            );
        }
        for name in ["a_B_z", "w_B_x", "omega_el_ref"] {
            assert!(
                !ssd.contains(&format!(r#"<ssd:Connector name="{name}""#)),
                "{name} is open, so it is not a connector: fmpy would drive it with 0"
            );
        }
        assert!(ssd.contains(r#"<ssd:Connector name="T_bal_el" kind="output">"#));
        assert!(
            ssd.contains("plant.a_B_z"),
            "the description names the open inputs"
        );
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
        assert_eq!(osp.matches("<VariableConnection>").count(), 7);
        assert!(osp.contains("<BaseStepSize>0.005</BaseStepSize>"));
    }

    #[test]
    fn default_experiment_carries_omsimulator_annotation() {
        for boundary in Boundary::ALL {
            let ssd = system_structure(&components(), boundary);
            // OMSimulator's reader takes the experiment's ssd:Annotations/ssc:Annotation of type
            // org.openmodelica, then oms:Annotations/oms:SimulationInformation in it; each
            // missing level is the deprecated format.
            let at = [
                "ssd:SystemStructureDescription",
                "ssd:DefaultExperiment",
                "ssd:Annotations",
                "ssc:Annotation",
            ];
            assert_eq!(attr(&find(&ssd, &at), "type"), Some("org.openmodelica"));
            assert_eq!(children(&ssd, "ssd:DefaultExperiment"), ["ssd:Annotations"]);
            let info = find(
                &ssd,
                &[&at[..], &["oms:Annotations", "oms:SimulationInformation"]].concat(),
            );
            let keys: Vec<&str> = info.iter().map(|(k, _)| k.as_str()).collect();
            assert_eq!(keys, ["resultFile", "loggingInterval", "bufferSize"]);
            assert_eq!(
                attr(&info, "resultFile"),
                Some(format!("{}_res.mat", boundary.ssd_name()).as_str())
            );
            let experiment = find(
                &ssd,
                &["ssd:SystemStructureDescription", "ssd:DefaultExperiment"],
            );
            assert_eq!(attr(&experiment, "stopTime"), Some("10"));
        }
    }

    #[test]
    fn aircraft_system_exposes_the_aircraft_boundary() {
        let c = components();
        let ssd = system_structure(&c, Boundary::Aircraft);
        assert_eq!(
            children(&ssd, "ssd:System"),
            [
                "ssd:Connectors",
                "ssd:Elements",
                "ssd:Connections",
                "ssd:Annotations"
            ],
            "{ssd}"
        );
        let boundary = aircraft_connectors(&c);
        let mut inputs: Vec<&str> = boundary.inputs.iter().map(|(n, _, _)| *n).collect();
        inputs.sort_unstable();
        let xyz = |prefixes: &[&str]| -> Vec<String> {
            prefixes
                .iter()
                .flat_map(|p| ["x", "y", "z"].map(|a| format!("{p}{a}")))
                .collect()
        };
        let ned = |prefixes: &[&str]| -> Vec<String> {
            prefixes
                .iter()
                .flat_map(|p| ["n", "e", "d"].map(|a| format!("{p}{a}")))
                .collect()
        };
        // Read by both: the aircraft's motion and the navigation's attitude.
        let both: Vec<String> = xyz(&["ac_f_", "ac_w_", "ac_dw_", "mount_f_"])
            .into_iter()
            .chain(["nav_roll", "nav_pitch", "nav_yaw"].map(String::from))
            .collect();
        // Read by the controller alone: the navigation's position and velocity, the target,
        // the pointing command.
        let pointing: Vec<String> = ned(&["nav_pos_", "nav_vel_", "target_", "target_vel_"])
            .into_iter()
            .chain(["pointing_mode", "psi_cmd", "theta_cmd"].map(String::from))
            .collect();
        let mut want: Vec<String> = both.iter().chain(&pointing).cloned().collect();
        want.sort_unstable();
        assert_eq!(inputs, want);
        for (name, type_name, readers) in &boundary.inputs {
            let expected: &[&str] = if both.iter().any(|n| n == name) {
                &["plant", "controller"]
            } else {
                &["controller"]
            };
            assert_eq!(
                *type_name,
                if *name == "pointing_mode" {
                    "Integer"
                } else {
                    "Real"
                }
            );
            assert_eq!(readers, expected, "{name}");
            for reader in readers {
                let wire = format!(
                    r#"<ssd:Connection startConnector="{name}" endElement="{reader}" endConnector="{name}"/>"#
                );
                assert!(ssd.contains(&wire), "{wire}");
            }
            assert!(ssd.contains(&format!(r#"<ssd:Connector name="{name}" kind="input">"#)));
        }
        let outputs: Vec<(&str, &str)> =
            boundary.outputs.iter().map(|(n, _, w)| (*n, *w)).collect();
        assert_eq!(
            outputs,
            [
                ("los_az", "plant"),
                ("los_el", "plant"),
                ("omega_los_el", "plant"),
                ("omega_los_xel", "plant"),
                ("los_bearing", "plant"),
                ("los_elevation", "plant"),
                ("point_error", "controller"),
                ("point_error_el", "controller"),
                ("point_error_xel", "controller"),
                ("target_range", "controller")
            ]
        );
        assert!(ssd.contains(
            r#"<ssd:Connection startElement="plant" startConnector="omega_los_el" endConnector="omega_los_el"/>"#
        ));
        // The loop itself is wired as in the default system (the voltages, and the
        // pointing outputs to the system); the base's inputs stay open.
        assert_eq!(ssd.matches("startElement=\"controller\"").count(), 6);
        assert!(!ssd.contains(r#"<ssd:Connector name="a_B_z""#));
        for file in ["resources/plant.ssv", "resources/aircraft.ssv"] {
            assert!(ssd.contains(&format!(r#"source="{file}""#)), "{file}");
        }
        let ssv = aircraft_parameter_values();
        assert!(
            ssv.contains(r#"<ssv:Parameter name="carrier_frame">"#)
                && ssv.contains(r#"<ssv:Integer value="1"/>"#),
            "{ssv}"
        );
        for (name, type_name, _) in AIRCRAFT_PARAMETERS {
            for component in &c {
                assert!(
                    component.variables.iter().any(|v| v.name == name
                        && v.type_name == type_name
                        && v.causality == "parameter"),
                    "{} has no {type_name} parameter {name}",
                    component.name
                );
            }
        }
    }
}
