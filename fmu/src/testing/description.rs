//! modelDescription.xml, GUID, table validation and documentation.

use super::*;

fn parse(xml: &str) -> Vec<(String, Vec<(String, String)>)> {
    crate::xml::elements(xml).expect("well-formed XML")
}

fn attr<'a>(e: &'a (String, Vec<(String, String)>), name: &str) -> Option<&'a str> {
    e.1.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
}

#[test]
fn model_description_matches_the_table() {
    let info = crate::info::of::<Lag>();
    let xml = &crate::xml::model_description_and_guid::<Lag>().1;
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
    assert!(!xml.contains("generationDateAndTime"));
    let elements = parse(xml);
    let root = &elements[0];
    assert_eq!(root.0, "fmiModelDescription");
    assert_eq!(attr(root, "guid"), Some(info.guid.as_str()));
    assert_eq!(
        attr(root, "description"),
        Some("First-order lag <test> & check")
    );
    let cs = elements.iter().find(|e| e.0 == "CoSimulation").unwrap();
    assert_eq!(attr(cs, "canSerializeFMUstate"), Some("true"));
    assert_eq!(attr(cs, "modelIdentifier"), Some("TestLag"));

    let scalars: Vec<_> = elements
        .iter()
        .filter(|e| e.0 == "ScalarVariable")
        .collect();
    assert_eq!(scalars.len(), LAG_VARIABLES.len());
    let names: Vec<_> = scalars.iter().map(|e| attr(e, "name").unwrap()).collect();
    assert_eq!(names, ["u", "y", "y_ff", "tau", "y0", "gain", "enabled"]);
    let position = elements
        .iter()
        .position(|e| e.0 == "ModelVariables")
        .unwrap();
    let typed: Vec<_> = elements[position..]
        .iter()
        .filter(|e| ["Real", "Integer", "Boolean"].contains(&e.0.as_str()))
        .collect();
    assert_eq!(attr(typed[0], "start"), Some("0"), "input start");
    assert_eq!(attr(typed[1], "start"), Some("0"), "exact output start");
    assert_eq!(attr(typed[2], "start"), None, "no start for calculated");
    assert_eq!(
        (
            attr(typed[3], "min"),
            attr(typed[3], "max"),
            attr(typed[3], "start")
        ),
        (Some("1e-6"), Some("1000000"), Some("1"))
    );
    assert_eq!(
        (typed[5].0.as_str(), attr(typed[5], "max")),
        ("Integer", Some("3"))
    );
    assert_eq!(attr(typed[6], "start"), Some("true"));

    let structure = elements
        .iter()
        .position(|e| e.0 == "ModelStructure")
        .unwrap();
    let initial = elements
        .iter()
        .position(|e| e.0 == "InitialUnknowns")
        .unwrap();
    let outputs: Vec<_> = elements[structure..initial]
        .iter()
        .filter(|e| e.0 == "Unknown")
        .collect();
    assert_eq!(outputs.len(), 2);
    assert_eq!(
        (attr(outputs[0], "index"), attr(outputs[0], "dependencies")),
        (Some("2"), Some(""))
    );
    assert_eq!(attr(outputs[0], "dependenciesKind"), Some(""));
    assert_eq!(
        (attr(outputs[1], "index"), attr(outputs[1], "dependencies")),
        (Some("3"), Some("1"))
    );
    assert_eq!(attr(outputs[1], "dependenciesKind"), Some("dependent"));
    let initial_unknowns: Vec<_> = elements[initial..]
        .iter()
        .filter(|e| e.0 == "Unknown")
        .map(|e| attr(e, "index").unwrap())
        .collect();
    assert_eq!(
        initial_unknowns,
        ["3"],
        "y has initial exact, y_ff is calculated"
    );

    let defined: Vec<_> = elements
        .iter()
        .filter(|e| e.0 == "Unit")
        .map(|e| attr(e, "name").unwrap())
        .collect();
    assert_eq!(defined, ["rad", "s"]);
    let categories: Vec<_> = elements
        .iter()
        .filter(|e| e.0 == "Category")
        .map(|e| attr(e, "name").unwrap())
        .collect();
    assert_eq!(
        categories,
        [
            "logStatusError",
            "logStatusDiscard",
            "logStatusWarning",
            "logEvents",
            "logCalls"
        ]
    );
}

#[test]
fn guid_is_stable_and_follows_the_table() {
    let guid = crate::info::of::<Lag>().guid.clone();
    assert_eq!(
        crate::xml::model_description_and_guid::<Lag>().0,
        guid,
        "deterministic"
    );
    assert_ne!(guid, crate::info::of::<Foreign>().guid);
    assert_eq!(guid.len(), 38);
    assert!(
        guid.chars()
            .all(|c| c.is_ascii_hexdigit() || "{}-".contains(c)),
        "usable as a directory name"
    );
    let (changed, _) = crate::xml::model_description_and_guid::<Foreign>();
    assert_ne!(changed, guid);
}

#[test]
fn every_variant_table_is_valid() {
    for e in crate::INSTANTIABLE {
        assert_eq!((e.validate)(), Ok(()), "{}", e.model_identifier);
        parse(&(e.model_description)());
        assert!((e.variable_count)() > 0);
    }
}

#[derive(Clone, Default, Serialize, Deserialize)]
struct Bad;

static BAD_VARIABLES: [Variable<Bad>; 4] = [
    Variable {
        name: "p",
        value_reference: 1,
        causality: C::Parameter,
        variability: Va::Continuous,
        initial: Some(Initial::Calculated),
        unit: Some("furlong"),
        min: Some(2.0),
        max: Some(1.0),
        description: "",
        depends_on: Some(&["q"]),
        access: Accessor::Real {
            get: |_| 0.0,
            set: None,
        },
    },
    Variable {
        name: "p",
        value_reference: 1,
        causality: C::Input,
        variability: Va::Continuous,
        initial: Some(Initial::Exact),
        unit: None,
        min: None,
        max: None,
        description: "",
        depends_on: None,
        access: Accessor::Integer {
            get: |_| 0,
            set: Some(|_, _| {}),
        },
    },
    Variable {
        name: "o",
        value_reference: 3,
        causality: C::Output,
        variability: Va::Tunable,
        initial: None,
        unit: None,
        min: None,
        max: None,
        description: "",
        depends_on: Some(&["o"]),
        access: Accessor::Boolean {
            get: |_| false,
            set: None,
        },
    },
    Variable {
        name: " l",
        value_reference: 70_000,
        causality: C::Local,
        variability: Va::Fixed,
        initial: Some(Initial::Exact),
        unit: None,
        min: None,
        max: None,
        description: "",
        depends_on: None,
        access: Accessor::Real {
            get: |_| 0.0,
            set: None,
        },
    },
];

impl Variant for Bad {
    const MODEL_IDENTIFIER: &'static str = "Bad";
    const DESCRIPTION: &'static str = "";
    fn variables() -> &'static [Variable<Self>] {
        &BAD_VARIABLES
    }
    const DEFAULT_EXPERIMENT: DefaultExperiment = DefaultExperiment {
        start_time: 0.0,
        stop_time: 0.0,
        tolerance: 1e-6,
        step_size: 0.1,
    };
    const DOCUMENTATION_HTML: &'static str = "";
    fn setup_experiment(&mut self, _: f64, _: Option<f64>) {}
    fn exit_initialization(&mut self) -> Result<(), String> {
        Ok(())
    }
    fn refresh_outputs(&mut self) {}
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), StepError> {
        Ok(())
    }
}

#[test]
fn validate_reports_every_broken_rule() {
    let errors = crate::xml::validate::<Bad>().unwrap_err().join("\n");
    for expected in [
        "causality Parameter with variability Continuous is illegal",
        "initial Some(Calculated) is illegal",
        "unit 'furlong' is not defined",
        "' l': a Real needs a unit",
        "min 2 > max 1",
        "need a setter",
        "only outputs have depends_on",
        "duplicate name",
        "duplicate value reference 1",
        "only Real variables can be continuous",
        "initial Some(Exact) is illegal for causality Input",
        "causality Output with variability Tunable is illegal",
        "'o': depends_on names 'o', which is not an input",
        "initial Some(Exact) is illegal for causality Local",
        "' l': the name must be non-empty",
        "value reference 70000 is above 65535",
        "the default experiment",
    ] {
        assert!(
            errors.contains(expected),
            "missing {expected:?} in\n{errors}"
        );
    }
}

#[test]
fn documentation_is_a_complete_page() {
    let html = crate::xml::documentation_html::<Lag>(&crate::info::of::<Lag>().guid);
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(html.contains("<title>TestLag</title>"));
    assert!(html.contains("First-order lag &lt;test&gt; &amp; check"));
    assert!(html.contains("<p>A lag for tests.</p>"));
    assert!(html.contains("<td><code>tau</code></td><td>parameter</td><td>fixed</td><td>Real</td><td>1</td><td>1e-6</td><td>1000000</td><td>s</td><td>time constant</td>"));
    assert!(html.contains("logCalls"));
    assert!(html.contains("Vibration rejection for inertially stabilized double gimbal platform using acceleration feedforward"));
    assert_eq!(html.matches("<tr>").count(), LAG_VARIABLES.len() + 1);
}

#[test]
fn reals_are_written_round_trip_exact() {
    for x in [
        0.1,
        1.0 / 3.0,
        1e-6,
        6.02214076e23,
        -2.5e-300,
        0.005,
        1e15,
        123456.789,
    ] {
        let text = crate::xml::fmt_real(x);
        assert_eq!(
            text.parse::<f64>().unwrap().to_bits(),
            x.to_bits(),
            "{text}"
        );
    }
    assert_eq!(crate::xml::fmt_real(1e-6), "1e-6");
}
