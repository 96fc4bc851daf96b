//! The XML schema of `modelDescription.xml`, mirrored one to one by serde structs (`@name`
//! fields are attributes): the writer ([`crate::xml`]) fills them from a
//! [`ModelDescription`](crate::types::ModelDescription), the reader ([`crate::read`]) gets them
//! from quick-xml and turns them back into one. Text the typed declaration holds as numbers,
//! flags and enumerations is text here; the two modules convert it. They are crate-private: the
//! only way in and out is the typed declaration of [`crate::types`].

use serde::{Deserialize, Serialize};

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Document {
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    #[serde(rename = "@guid")]
    pub guid: String,
    #[serde(rename = "@description")]
    pub description: String,
    #[serde(rename = "@author")]
    pub author: String,
    #[serde(rename = "@version")]
    pub version: String,
    #[serde(rename = "@copyright", default, skip_serializing_if = "String::is_empty")]
    pub copyright: String,
    #[serde(rename = "@license", default, skip_serializing_if = "String::is_empty")]
    pub license: String,
    #[serde(rename = "@generationTool")]
    pub generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    pub variable_naming_convention: String,
    #[serde(rename = "@numberOfEventIndicators")]
    pub number_of_event_indicators: u32,
    #[serde(rename = "ModelExchange", default, skip_serializing_if = "Option::is_none")]
    pub model_exchange: Option<ModelExchange>,
    #[serde(rename = "CoSimulation")]
    pub co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions", default, skip_serializing_if = "UnitDefinitions::is_empty")]
    pub unit_definitions: UnitDefinitions,
    #[serde(rename = "TypeDefinitions", default, skip_serializing_if = "TypeDefinitions::is_empty")]
    pub type_definitions: TypeDefinitions,
    #[serde(rename = "LogCategories")]
    pub log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    pub default_experiment: Experiment,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    pub model_structure: ModelStructure,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: String,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    pub can_handle_variable_communication_step_size: String,
    #[serde(rename = "@canInterpolateInputs")]
    pub can_interpolate_inputs: String,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    pub max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    pub can_run_asynchronuously: String,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: String,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    pub can_not_use_memory_management_functions: String,
    #[serde(rename = "@canGetAndSetFMUstate")]
    pub can_get_and_set_fmu_state: String,
    #[serde(rename = "@canSerializeFMUstate")]
    pub can_serialize_fmu_state: String,
    #[serde(rename = "@providesDirectionalDerivative")]
    pub provides_directional_derivative: String,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ModelExchange {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: String,
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    pub completed_integrator_step_not_needed: String,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: String,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    pub can_not_use_memory_management_functions: String,
    #[serde(rename = "@canGetAndSetFMUstate")]
    pub can_get_and_set_fmu_state: String,
    #[serde(rename = "@canSerializeFMUstate")]
    pub can_serialize_fmu_state: String,
    #[serde(rename = "@providesDirectionalDerivative")]
    pub provides_directional_derivative: String,
}

#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct UnitDefinitions {
    #[serde(rename = "Unit", default)]
    pub units: Vec<UnitXml>,
}

impl UnitDefinitions {
    fn is_empty(&self) -> bool {
        self.units.is_empty()
    }
}

#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct TypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    pub types: Vec<SimpleTypeXml>,
}

impl TypeDefinitions {
    fn is_empty(&self) -> bool {
        self.types.is_empty()
    }
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct SimpleTypeXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    #[serde(rename = "Enumeration")]
    pub enumeration: EnumerationXml,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct EnumerationXml {
    #[serde(rename = "Item", default)]
    pub items: Vec<ItemXml>,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ItemXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@value")]
    pub value: i32,
    #[serde(rename = "@description", default, skip_serializing_if = "String::is_empty")]
    pub description: String,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct UnitXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "BaseUnit")]
    pub base: BaseUnitXml,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct BaseUnitXml {
    #[serde(rename = "@kg", default, skip_serializing_if = "is_zero")]
    pub kg: i32,
    #[serde(rename = "@m", default, skip_serializing_if = "is_zero")]
    pub m: i32,
    #[serde(rename = "@s", default, skip_serializing_if = "is_zero")]
    pub s: i32,
    #[serde(rename = "@A", default, skip_serializing_if = "is_zero")]
    pub a: i32,
    #[serde(rename = "@K", default, skip_serializing_if = "is_zero")]
    pub k: i32,
    #[serde(rename = "@mol", default, skip_serializing_if = "is_zero")]
    pub mol: i32,
    #[serde(rename = "@cd", default, skip_serializing_if = "is_zero")]
    pub cd: i32,
    #[serde(rename = "@rad", default, skip_serializing_if = "is_zero")]
    pub rad: i32,
}

fn is_zero(x: &i32) -> bool {
    *x == 0
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct LogCategories {
    #[serde(rename = "Category", default)]
    pub categories: Vec<CategoryXml>,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct CategoryXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description")]
    pub description: String,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Experiment {
    #[serde(rename = "@startTime")]
    pub start_time: String,
    #[serde(rename = "@stopTime")]
    pub stop_time: String,
    #[serde(rename = "@stepSize")]
    pub step_size: String,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    pub variables: Vec<ScalarVariableXml>,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ScalarVariableXml {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@description")]
    pub description: String,
    #[serde(rename = "@causality")]
    pub causality: String,
    #[serde(rename = "@variability")]
    pub variability: String,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    pub initial: Option<String>,
    #[serde(rename = "$value")]
    pub kind: TypeXml,
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) enum TypeXml {
    Real {
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<String>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<String>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<String>,
        /// Model Exchange: the 1-based index of the state this variable is the derivative of.
        #[serde(rename = "@derivative", default, skip_serializing_if = "Option::is_none")]
        derivative: Option<usize>,
    },
    Integer {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<i32>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<i32>,
    },
    Boolean {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
    },
    Enumeration {
        #[serde(rename = "@declaredType")]
        declared_type: String,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
    String {
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<String>,
    },
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ModelStructure {
    #[serde(rename = "Outputs", default, skip_serializing_if = "Unknowns::is_empty")]
    pub outputs: Unknowns,
    #[serde(rename = "Derivatives", default, skip_serializing_if = "Unknowns::is_empty")]
    pub derivatives: Unknowns,
    #[serde(rename = "InitialUnknowns", default, skip_serializing_if = "Unknowns::is_empty")]
    pub initial_unknowns: Unknowns,
}

#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Unknowns {
    #[serde(rename = "Unknown", default)]
    pub unknowns: Vec<UnknownXml>,
}

impl Unknowns {
    fn is_empty(&self) -> bool {
        self.unknowns.is_empty()
    }
}

#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct UnknownXml {
    #[serde(rename = "@index")]
    pub index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    pub dependencies: Option<String>,
}
