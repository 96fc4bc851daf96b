//! The `.ssp` archives (SSP 1.0) of the systems declared in `systems`.
//!
//! ```text
//! SystemStructure.ssd          the default parameter set (the paper's scenario)
//! <set>.ssd                    one variant per further parameter set
//! resources/<model>.fmu        the FMUs, byte for byte those written beside the archive
//! resources/<set>_<instance>.ssv   each set's parameters of each instance
//! ```
//!
//! Each SSD binds one parameter set: SSP applies every binding of a component
//! (later ones taking priority), so the scenarios are variants, not several
//! bindings. Connector types and kinds come from the FMUs' model
//! descriptions, and the declaration is checked against them first: a
//! connection from a variable that is not an output, into one that is not an
//! input, between different types, or a parameter the model does not have
//! stops the packaging.
//!
//! The SSD carries two vendor annotations besides the standard content: the
//! OMSimulator master and step size (in the system, as OMSimulator exports
//! it) and the OSP fixed-step algorithm (in the default experiment, read by
//! libcosim). Their namespaces are declared on the root element: libcosim
//! takes every attribute of `osp:Algorithm` for an algorithm.

use crate::archive::{self, Entry};
use crate::description::Description;
use crate::systems::{Connection, Instance, ParameterSet, System, Value, STEP_SIZE};
use quick_xml::escape::escape;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Why no system may set or connect an FMI Enumeration (the plant's `actuation`, the
/// controller's `trajectory`): SSP 1.0 writes such a value as `<ssv:Enumeration value="item
/// name"/>` on an `<ssc:Enumeration name="..."/>` connector that refers to an `ssc:Enumeration`
/// of the SSD, and libcosim (libcosimpy 0.0.6) stops with a panic on both. The systems keep
/// these parameters at their start values; a variant that needs another item is a job for the
/// importer's own start values, not for the SSP.
const ENUMERATION_UNSUPPORTED: &str = "an Enumeration: SSP 1.0 writes it as ssv:Enumeration on an ssc:Enumeration \
     connector, which libcosim cannot read, so the declared systems leave enumerations at their start values";

/// The model descriptions of a system's FMUs, by model identifier.
pub type Models<'a> = HashMap<&'a str, &'a Description>;

/// The SSD file of the `index`-th parameter set: the default is `SystemStructure.ssd`.
pub fn ssd_name(system: &System, index: usize) -> String {
    if index == 0 {
        "SystemStructure.ssd".into()
    } else {
        format!("{}.ssd", system.parameter_sets[index].name)
    }
}

/// The `name` of the `index`-th SSD: the system's for the default, the set's for a variant (as its
/// file is named), so that each variant of an archive has its own name (OMSimulator keys the
/// variants of an SSP by it).
pub fn ssd_system_name(system: &System, index: usize) -> &'static str {
    if index == 0 {
        system.name
    } else {
        system.parameter_sets[index].name
    }
}

/// Where a set's parameters of one instance are stored, relative to the SSD.
pub fn ssv_name(set: &ParameterSet, instance: &str) -> String {
    format!("resources/{}_{instance}.ssv", set.name)
}

fn fmu_name(model: &str) -> String {
    format!("resources/{model}.fmu")
}

/// The model description of `instance`.
fn model_of<'a>(system: &System, models: &Models<'a>, instance: &str) -> Result<&'a Description, String> {
    let i = system.instances.iter().find(|i| i.name == instance).ok_or(format!("no instance {instance:?}"))?;
    models.get(i.model).copied().ok_or(format!("{instance}: model {} is not packaged", i.model))
}

/// Checks one connection against the two models: output -> input, one type.
fn check_connection(system: &System, models: &Models, c: &Connection) -> Result<(), String> {
    let what = format!("{}.{} -> {}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector);
    let start = model_of(system, models, c.start_element)?;
    let end = model_of(system, models, c.end_element)?;
    let out = start
        .variable(c.start_connector)
        .ok_or(format!("{what}: {} has no {}", start.model_identifier, c.start_connector))?;
    let inp =
        end.variable(c.end_connector).ok_or(format!("{what}: {} has no {}", end.model_identifier, c.end_connector))?;
    if out.causality != "output" || inp.causality != "input" {
        return Err(format!("{what}: connects a {} to a {}", out.causality, inp.causality));
    }
    if out.type_name == "Enumeration" || inp.type_name == "Enumeration" {
        return Err(format!("{what}: {ENUMERATION_UNSUPPORTED}"));
    }
    if out.type_name != inp.type_name {
        return Err(format!("{what}: {} into {}", out.type_name, inp.type_name));
    }
    Ok(())
}

/// Checks a parameter set: each value set once, on a tunable-before-start
/// parameter of its instance's model, with the model's type.
fn check_parameters(system: &System, models: &Models, set: &ParameterSet) -> Result<(), String> {
    let mut seen = HashSet::new();
    for p in &set.parameters {
        let what = format!("parameter set {}: {}.{}", set.name, p.instance, p.name);
        if !seen.insert((p.instance, p.name)) {
            return Err(format!("{what} is set twice"));
        }
        let md = model_of(system, models, p.instance)?;
        let v = md.variable(p.name).ok_or(format!("{what}: {} has no such variable", md.model_identifier))?;
        if v.causality != "parameter" || v.variability == "constant" {
            return Err(format!("{what} is a {} {}, not a parameter", v.variability, v.causality));
        }
        if v.type_name == "Enumeration" {
            return Err(format!("{what}: {ENUMERATION_UNSUPPORTED}"));
        }
        if v.type_name != p.value.type_name() {
            return Err(format!("{what}: the model's type is {}, the value is {}", v.type_name, p.value.type_name()));
        }
    }
    Ok(())
}

/// Checks the whole declaration against the model descriptions.
pub fn validate(system: &System, models: &Models) -> Result<(), String> {
    let mut inputs = HashSet::new();
    for c in &system.connections {
        check_connection(system, models, c)?;
        if !inputs.insert((c.end_element, c.end_connector)) {
            return Err(format!("{}.{} is driven twice", c.end_element, c.end_connector));
        }
    }
    for &(instance, name) in &system.observed {
        let md = model_of(system, models, instance)?;
        if md.variable(name).map(|v| v.causality.as_str()) != Some("output") {
            return Err(format!("observed {instance}.{name} is not an output of {}", md.model_identifier));
        }
    }
    let mut names = HashSet::new();
    for set in &system.parameter_sets {
        if !names.insert(set.name) || set.name == "SystemStructure" {
            return Err(format!("parameter set name {:?} repeats or is reserved", set.name));
        }
        check_parameters(system, models, set)?;
    }
    if system.parameter_sets.is_empty() {
        return Err(format!("{} has no parameter set", system.name));
    }
    Ok(())
}

/// The connectors of `instance`: its connected variables, its observed
/// outputs, then the parameters any set gives it, each once, in order of
/// first appearance.
fn connectors<'a>(system: &'a System, instance: &str) -> Vec<&'a str> {
    let connected = system
        .connections
        .iter()
        .flat_map(|c| [(c.start_element, c.start_connector), (c.end_element, c.end_connector)]);
    let observed = system.observed.iter().copied();
    let mine = connected.chain(observed).filter(|(e, _)| *e == instance).map(|(_, name)| name);
    let parameters = system.parameter_sets.iter().flat_map(|s| s.of(instance).map(|p| p.name));
    let mut seen = HashSet::new();
    mine.chain(parameters).filter(|name| seen.insert(*name)).collect()
}

/// `<ssd:Connector>` lines of one component.
fn render_connectors(names: &[&str], md: &Description) -> String {
    names
        .iter()
        .filter_map(|name| md.variable(name))
        .map(|v| {
            format!(
                "          <ssd:Connector name=\"{}\" kind=\"{}\"><ssc:{}/></ssd:Connector>\n",
                escape(&v.name),
                escape(&v.causality),
                v.type_name
            )
        })
        .collect()
}

/// One `<ssd:Component>`, bound to `set`'s SSV if the set has values for it.
fn render_component(
    system: &System,
    models: &Models,
    set: &ParameterSet,
    instance: &Instance,
) -> Result<String, String> {
    let md = model_of(system, models, instance.name)?;
    let binding = if set.of(instance.name).next().is_some() {
        format!(
            "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding source=\"{}\"/>\n        </ssd:ParameterBindings>\n",
            escape(ssv_name(set, instance.name).as_str())
        )
    } else {
        String::new()
    };
    let mut xml = format!(
        "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"{}\">\n",
        escape(instance.name),
        escape(fmu_name(instance.model).as_str())
    );
    xml += "        <ssd:Connectors>\n";
    xml += &render_connectors(&connectors(system, instance.name), md);
    xml += "        </ssd:Connectors>\n";
    xml += &binding;
    xml += "      </ssd:Component>\n";
    Ok(xml)
}

/// The SSD of `system` bound to its `index`-th parameter set.
pub fn render_ssd(system: &System, models: &Models, index: usize) -> Result<String, String> {
    let set = &system.parameter_sets[index];
    let mut components = String::new();
    for instance in &system.instances {
        components += &render_component(system, models, set, instance)?;
    }
    let connections: String = system
        .connections
        .iter()
        .map(|c| {
            format!(
                "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>\n",
                escape(c.start_element),
                escape(c.start_connector),
                escape(c.end_element),
                escape(c.end_connector)
            )
        })
        .collect();
    let step = Value::Real(STEP_SIZE).text();
    let stop = Value::Real(set.stop_time).text();
    Ok(format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="{name}" description="{description} ({set_name}: {set_description})" generationTool="package-fmus {version}">
  <ssd:System name="Root" description="{description}">
    <ssd:Elements>
{components}    </ssd:Elements>
    <ssd:Connections>
{connections}    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="{step}" absoluteTolerance="0.0001" relativeTolerance="0.0001"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm>
          <osp:FixedStepAlgorithm baseStepSize="{step}"/>
        </osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"#,
        name = escape(ssd_system_name(system, index)),
        description = escape(system.description),
        set_name = escape(set.name),
        set_description = escape(set.description),
        version = env!("CARGO_PKG_VERSION"),
    ))
}

/// The SSV of `set`'s values for `instance` (bare variable names), or None
/// if the set has none for it.
pub fn render_ssv(set: &ParameterSet, instance: &str) -> Option<String> {
    let parameters: String = set
        .of(instance)
        .map(|p| {
            format!(
                "    <ssv:Parameter name=\"{}\"><ssv:{} value=\"{}\"/></ssv:Parameter>\n",
                escape(p.name),
                p.value.type_name(),
                p.value.text()
            )
        })
        .collect();
    if parameters.is_empty() {
        return None;
    }
    Some(format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="{name}" description="{description}">
  <ssv:Parameters>
{parameters}  </ssv:Parameters>
</ssv:ParameterSet>
"#,
        name = escape(set.name),
        description = escape(set.description),
    ))
}

/// Every text file of the archive: the SSDs, then the SSVs.
pub fn text_files(system: &System, models: &Models) -> Result<Vec<(String, String)>, String> {
    validate(system, models)?;
    let mut files = Vec::new();
    for index in 0..system.parameter_sets.len() {
        files.push((ssd_name(system, index), render_ssd(system, models, index)?));
    }
    for set in &system.parameter_sets {
        for instance in &system.instances {
            if let Some(ssv) = render_ssv(set, instance.name) {
                files.push((ssv_name(set, instance.name), ssv));
            }
        }
    }
    Ok(files)
}

/// Writes `<out>/<system>.ssp` from the FMUs packaged in this run
/// (`packaged`: each .fmu written and its description).
pub fn write(out: &Path, system: &System, packaged: &[(PathBuf, Description)]) -> Result<PathBuf, String> {
    let models: Models = packaged.iter().map(|(_, md)| (md.model_identifier.as_str(), md)).collect();
    let texts = text_files(system, &models)?;
    let mut fmus = Vec::new();
    let mut seen = HashSet::new();
    for instance in system.instances.iter().filter(|i| seen.insert(i.model)) {
        let (path, _) = packaged
            .iter()
            .find(|(_, md)| md.model_identifier == instance.model)
            .ok_or(format!("{} is not packaged", instance.model))?;
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        fmus.push((fmu_name(instance.model), bytes));
    }
    let mut entries: Vec<Entry> = texts.iter().map(|(name, text)| Entry::text(name, text.as_bytes())).collect();
    entries.extend(fmus.iter().map(|(name, bytes)| Entry::stored(name, bytes)));
    let ssp = out.join(format!("{}.ssp", system.name));
    archive::write_zip(&ssp, &entries)?;
    Ok(ssp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::description::Variable;
    use crate::systems::{self, Parameter, COMMANDS, GPS_FIXES, SENSORS, STATE, STATE_AGE, TERRAIN};
    use quick_xml::events::Event;
    use quick_xml::Reader;

    fn variable(name: &str, causality: &str, type_name: &str) -> Variable {
        Variable {
            name: name.into(),
            causality: causality.into(),
            variability: if causality == "parameter" {
                "fixed"
            } else if type_name == "Real" {
                "continuous"
            } else {
                "discrete"
            }
            .into(),
            description: String::new(),
            type_name: type_name.into(),
            unit: String::new(),
            start: String::new(),
            min: String::new(),
            max: String::new(),
        }
    }

    fn model(identifier: &str, variables: Vec<Variable>) -> Description {
        Description {
            model_name: identifier.into(),
            model_identifier: identifier.into(),
            description: String::new(),
            guid: String::new(),
            model_exchange: false,
            generation_tool: String::new(),
            default_experiment: Vec::new(),
            variables,
        }
    }

    fn of(names: &[&str], causality: &str) -> Vec<Variable> {
        names.iter().map(|n| variable(n, causality, "Real")).collect()
    }

    /// Stand-ins with the interface of the three FMUs (the real descriptions
    /// are checked by the packaging run and by the Python tests).
    fn stand_ins() -> Vec<Description> {
        let noise = ["acc_noise_std", "gps_noise_std", "gps_period", "enc_noise_std"];
        let mut plant = [of(&COMMANDS, "input"), of(&STATE, "output"), of(&SENSORS, "output")].concat();
        plant.extend([of(&["x0", "y0", "theta0"], "parameter"), of(&noise, "parameter")].concat());
        plant.push(variable("seed", "parameter", "Integer"));
        plant.push(variable("actuation", "parameter", "Enumeration"));
        plant.push(variable(GPS_FIXES[0], "output", "Integer"));
        let mut estimator = [
            of(&SENSORS, "input"),
            of(&["gps_valid"], "input"),
            of(&STATE, "output"),
            of(&TERRAIN, "output"),
            of(&STATE_AGE, "output"),
        ]
        .concat();
        estimator.push(variable(GPS_FIXES[0], "input", "Integer"));
        estimator.extend([of(&noise, "parameter"), of(&["theta0"], "parameter")].concat());
        let controller = [
            of(&STATE, "input"),
            of(&TERRAIN, "input"),
            of(&STATE_AGE, "input"),
            of(&COMMANDS, "output"),
            of(&["e1"], "output"),
            of(&["v_ref", "omega_ref"], "parameter"),
        ]
        .concat();
        vec![
            model("TrackedVehiclePlant", plant),
            model("TrackedVehicleEstimator", estimator),
            model("TrackedVehicleController", controller),
        ]
    }

    fn models(descriptions: &[Description]) -> Models<'_> {
        descriptions.iter().map(|md| (md.model_identifier.as_str(), md)).collect()
    }

    /// (element name, attributes) of every start/empty element of `xml`.
    fn elements(xml: &str) -> Vec<(String, HashMap<String, String>)> {
        let mut reader = Reader::from_str(xml);
        let mut found = Vec::new();
        loop {
            match reader.read_event().expect("well-formed XML") {
                Event::Start(e) | Event::Empty(e) => {
                    let attributes = e
                        .attributes()
                        .map(|a| {
                            let a = a.unwrap();
                            (
                                String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                                a.unescape_value().unwrap().into_owned(),
                            )
                        })
                        .collect();
                    found.push((String::from_utf8_lossy(e.name().as_ref()).into_owned(), attributes));
                }
                Event::Eof => return found,
                _ => {}
            }
        }
    }

    fn named<'a>(
        xml: &'a [(String, HashMap<String, String>)],
        name: &'a str,
    ) -> impl Iterator<Item = &'a HashMap<String, String>> {
        xml.iter().filter(move |(n, _)| n == name).map(|(_, a)| a)
    }

    #[test]
    fn the_declared_systems_validate_against_the_models_interfaces() {
        let descriptions = stand_ins();
        for system in systems::all() {
            validate(&system, &models(&descriptions)).unwrap();
        }
    }

    #[test]
    fn the_ssd_lists_every_connection_in_declaration_order() {
        let descriptions = stand_ins();
        let system = systems::estimated_loop();
        let xml = elements(&render_ssd(&system, &models(&descriptions), 0).unwrap());
        let connections: Vec<_> = named(&xml, "ssd:Connection")
            .map(|a| {
                (
                    a["startElement"].clone(),
                    a["startConnector"].clone(),
                    a["endElement"].clone(),
                    a["endConnector"].clone(),
                )
            })
            .collect();
        let declared: Vec<_> = system
            .connections
            .iter()
            .map(|c| (c.start_element.into(), c.start_connector.into(), c.end_element.into(), c.end_connector.into()))
            .collect();
        assert_eq!(connections, declared);
    }

    #[test]
    fn components_carry_connectors_typed_by_the_model_and_their_set() {
        let descriptions = stand_ins();
        let system = systems::state_feedback_loop();
        let ssd = render_ssd(&system, &models(&descriptions), 0).unwrap();
        let xml = elements(&ssd);
        let components: Vec<_> =
            named(&xml, "ssd:Component").map(|a| (a["name"].clone(), a["source"].clone())).collect();
        assert_eq!(
            components,
            [
                ("plant".to_string(), "resources/TrackedVehiclePlant.fmu".to_string()),
                ("controller".to_string(), "resources/TrackedVehicleController.fmu".to_string())
            ]
        );
        let kinds: Vec<_> = named(&xml, "ssd:Connector").map(|a| (a["name"].clone(), a["kind"].clone())).collect();
        assert!(kinds.contains(&("seed".into(), "parameter".into())), "a parameter of any set is a connector");
        assert!(kinds.contains(&("F_l_cmd".into(), "input".into())));
        assert_eq!(kinds.iter().filter(|(n, _)| n == "x").count(), 2, "plant.x and controller.x, each once");
        assert!(ssd.contains("<ssd:Connector name=\"seed\" kind=\"parameter\"><ssc:Integer/>"));
        let bindings: Vec<_> = named(&xml, "ssd:ParameterBinding").map(|a| a["source"].clone()).collect();
        assert_eq!(bindings, ["resources/paper_plant.ssv"], "the paper's set leaves the controller at its defaults");
    }

    #[test]
    fn the_count_of_gps_fixes_is_an_integer_connector_at_both_ends() {
        let descriptions = stand_ins();
        let ssd = render_ssd(&systems::estimated_loop(), &models(&descriptions), 0).unwrap();
        assert!(ssd.contains("<ssd:Connector name=\"gps_fix_count\" kind=\"output\"><ssc:Integer/>"), "{ssd}");
        assert!(ssd.contains("<ssd:Connector name=\"gps_fix_count\" kind=\"input\"><ssc:Integer/>"), "{ssd}");
    }

    #[test]
    fn the_ssd_carries_the_experiment_and_both_vendor_annotations() {
        let descriptions = stand_ins();
        let system = systems::estimated_loop();
        let tramming = system.parameter_sets.iter().position(|s| s.name == "tramming").unwrap();
        let xml = elements(&render_ssd(&system, &models(&descriptions), tramming).unwrap());
        let experiment = named(&xml, "ssd:DefaultExperiment").next().unwrap();
        assert_eq!((experiment["startTime"].as_str(), experiment["stopTime"].as_str()), ("0", "20"));
        let master = named(&xml, "oms:FixedStepMaster").next().unwrap();
        assert_eq!((master["description"].as_str(), master["stepSize"].as_str()), ("oms-ma", "0.001"));
        assert_eq!(named(&xml, "osp:FixedStepAlgorithm").next().unwrap()["baseStepSize"], "0.001");
        let types: Vec<_> = named(&xml, "ssc:Annotation").map(|a| a["type"].clone()).collect();
        assert_eq!(types, ["org.openmodelica", "com.opensimulationplatform"]);
    }

    #[test]
    fn the_system_lists_the_plants_state_though_nothing_reads_it() {
        let descriptions = stand_ins();
        let xml = elements(&render_ssd(&systems::estimated_loop(), &models(&descriptions), 0).unwrap());
        let plant: Vec<_> = xml
            .iter()
            .skip_while(|(n, a)| !(n == "ssd:Component" && a["name"] == "plant"))
            .skip(1)
            .take_while(|(n, _)| n != "ssd:Component")
            .filter(|(n, a)| n == "ssd:Connector" && a["kind"] == "output")
            .map(|(_, a)| a["name"].clone())
            .collect();
        assert_eq!(plant, [&SENSORS[..], &GPS_FIXES[..], &STATE[..]].concat());
    }

    #[test]
    fn ssvs_hold_bare_names_and_typed_values() {
        let system = systems::estimated_loop();
        let noisy = system.parameter_sets.iter().find(|s| s.name == "noisy").unwrap();
        let xml = elements(&render_ssv(noisy, "plant").unwrap());
        assert_eq!(named(&xml, "ssv:ParameterSet").next().unwrap()["name"], "noisy");
        let names: Vec<_> = named(&xml, "ssv:Parameter").map(|a| a["name"].clone()).collect();
        assert_eq!(names.first().map(String::as_str), Some("x0"));
        assert_eq!(named(&xml, "ssv:Integer").next().unwrap()["value"], "1");
        assert!(render_ssv(&system.parameter_sets[0], "controller").is_none());
    }

    #[test]
    fn file_names_put_the_default_first_and_the_variants_beside_it() {
        let descriptions = stand_ins();
        let files = text_files(&systems::estimated_loop(), &models(&descriptions)).unwrap();
        let names: Vec<_> = files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(&names[..3], ["SystemStructure.ssd", "tramming.ssd", "noisy.ssd"]);
        assert!(names.contains(&"resources/noisy_estimator.ssv"));
        assert!(!names.contains(&"resources/paper_controller.ssv"));
    }

    #[test]
    fn each_variant_of_an_archive_has_its_own_name() {
        let descriptions = stand_ins();
        for system in systems::all() {
            let names: Vec<String> = (0..system.parameter_sets.len())
                .map(|i| {
                    let ssd = render_ssd(&system, &models(&descriptions), i).unwrap();
                    named(&elements(&ssd), "ssd:SystemStructureDescription").next().unwrap()["name"].clone()
                })
                .collect();
            assert_eq!(names, [system.name, "tramming", "noisy"], "{}", system.name);
        }
    }

    #[test]
    fn names_are_escaped() {
        let mut system = systems::state_feedback_loop();
        system.description = "plant <-> \"controller\" & co";
        let descriptions = stand_ins();
        let ssd = render_ssd(&system, &models(&descriptions), 0).unwrap();
        assert!(ssd.contains("plant &lt;-&gt; &quot;controller&quot; &amp; co"));
        elements(&ssd);
    }

    fn rejected(edit: impl FnOnce(&mut System)) -> String {
        let descriptions = stand_ins();
        let mut system = systems::estimated_loop();
        edit(&mut system);
        validate(&system, &models(&descriptions)).unwrap_err()
    }

    #[test]
    fn an_unknown_or_misdirected_connection_is_refused() {
        assert!(rejected(|s| s.connections[0].end_connector = "acc9_x").contains("has no acc9_x"));
        assert!(rejected(|s| {
            let c = &mut s.connections[0];
            (c.start_element, c.end_element) = (c.end_element, c.start_element);
        })
        .contains("connects a input to a output"));
        assert!(rejected(|s| {
            let again = s.connections[0].clone();
            s.connections.push(again);
        })
        .contains("driven twice"));
        assert!(rejected(|s| s.observed.push(("plant", "x0"))).contains("not an output"));
    }

    #[test]
    fn a_parameter_the_model_lacks_or_mistypes_is_refused() {
        let set = |s: &mut System, p: Parameter| s.parameter_sets[0].parameters.push(p);
        assert!(rejected(|s| set(s, Parameter { instance: "plant", name: "z0", value: Value::Real(0.0) }))
            .contains("has no such variable"));
        assert!(rejected(|s| set(s, Parameter { instance: "plant", name: "x", value: Value::Real(0.0) }))
            .contains("not a parameter"));
        assert!(rejected(|s| set(s, Parameter { instance: "plant", name: "seed", value: Value::Real(1.0) }))
            .contains("the model's type is Integer"));
        assert!(rejected(|s| set(s, Parameter { instance: "plant", name: "x0", value: Value::Real(1.0) }))
            .contains("set twice"));
        assert!(rejected(|s| set(s, Parameter { instance: "wheel", name: "r", value: Value::Real(1.0) }))
            .contains("no instance"));
        assert!(rejected(|s| set(s, Parameter { instance: "plant", name: "actuation", value: Value::Integer(1) }))
            .contains("an Enumeration: SSP 1.0 writes it as ssv:Enumeration"));
    }
}
