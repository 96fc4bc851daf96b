//! The declaration of an FMI 2.0 Co-Simulation model.

use std::borrow::Cow;

/// An enumeration of the standard's, with the attribute text of each value: the writer and the
/// reader take the text from here.
macro_rules! attribute_enum {
    ($(#[$doc:meta])* $name:ident { $($variant:ident = $text:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $($variant),+
        }

        impl $name {
            /// Every value, in the standard's order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The text of the value in `modelDescription.xml`.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// The value written as `text`, if it is one.
            pub fn from_name(text: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| v.name() == text)
            }
        }
    };
}

attribute_enum! {
    /// `causality` of a scalar variable (FMI 2.0, section 2.2.7).
    Causality {
        Parameter = "parameter",
        CalculatedParameter = "calculatedParameter",
        Input = "input",
        Output = "output",
        Local = "local",
        Independent = "independent",
    }
}

attribute_enum! {
    /// `variability` of a scalar variable.
    Variability {
        Constant = "constant",
        Fixed = "fixed",
        Tunable = "tunable",
        Discrete = "discrete",
        Continuous = "continuous",
    }
}

attribute_enum! {
    /// `initial` of a scalar variable.
    Initial {
        Exact = "exact",
        Approx = "approx",
        Calculated = "calculated",
    }
}

/// The base type of a variable, with its type-specific attributes.
#[derive(Clone, Debug, PartialEq)]
pub enum TypeAttributes {
    Real {
        /// Name of a unit that [`crate::si_unit`] knows, `None` if dimensionless.
        unit: Option<&'static str>,
        min: Option<f64>,
        max: Option<f64>,
    },
    Integer {
        min: Option<i32>,
        max: Option<i32>,
    },
    Boolean,
    String,
    /// An FMI 2.0 `Enumeration`: an Integer (set and read with `fmi2SetInteger`/`fmi2GetInteger`)
    /// whose values are the items of its declared type, written into `TypeDefinitions`.
    Enumeration {
        declared_type: SimpleType,
    },
}

/// One `Item` of an enumeration type. Declared as a constant ([`EnumerationItem::new`]) or read
/// from XML (owned text).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EnumerationItem {
    pub name: Cow<'static, str>,
    pub value: i32,
    pub description: Cow<'static, str>,
}

impl EnumerationItem {
    /// An item declared in the source.
    pub const fn new(name: &'static str, value: i32, description: &'static str) -> Self {
        EnumerationItem { name: Cow::Borrowed(name), value, description: Cow::Borrowed(description) }
    }
}

/// A `SimpleType` of `TypeDefinitions` with an `Enumeration` element (FMI 2.0, section 2.2.3).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SimpleType {
    pub name: Cow<'static, str>,
    pub description: Cow<'static, str>,
    pub items: Cow<'static, [EnumerationItem]>,
}

impl SimpleType {
    /// A type declared in the source; `items` is a constant of its own
    /// (`const ITEMS: &[EnumerationItem] = &[...]`), which a constant can borrow.
    pub const fn new(name: &'static str, description: &'static str, items: &'static [EnumerationItem]) -> Self {
        SimpleType { name: Cow::Borrowed(name), description: Cow::Borrowed(description), items: Cow::Borrowed(items) }
    }

    /// The item with this value, if any.
    pub fn item(&self, value: i32) -> Option<&EnumerationItem> {
        self.items.iter().find(|i| i.value == value)
    }

    /// The items as `0 (circle), 1 (waypoints)`, for messages.
    pub fn listing(&self) -> String {
        let items: Vec<String> = self.items.iter().map(|i| format!("{} ({})", i.value, i.name)).collect();
        items.join(", ")
    }
}

/// A start value, of the variable's own type.
#[derive(Clone, Debug, PartialEq)]
pub enum StartValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One `ScalarVariable`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` means the standard's default for this causality and variability.
    pub initial: Option<Initial>,
    pub attributes: TypeAttributes,
    pub start: Option<StartValue>,
    /// For outputs: the inputs (by value reference) this output depends on
    /// directly, within the same communication point. `None`: unknown (all).
    pub output_dependencies: Option<Vec<u32>>,
    /// For outputs that are initial unknowns: the inputs (by value reference) this output depends
    /// on in initialization mode; the description adds every variable with `initial = "exact"`
    /// (the parameters), the other knowns of initialization mode. `None`: unknown (all).
    pub initial_dependencies: Option<Vec<u32>>,
}

impl ScalarVariable {
    /// The `initial` in force, explicit or by the standard's defaults
    /// (FMI 2.0, table in section 2.2.7).
    pub fn effective_initial(&self) -> Option<Initial> {
        if self.initial.is_some() {
            return self.initial;
        }
        use Causality as C;
        use Variability as V;
        match (self.causality, self.variability) {
            (C::Input, _) | (C::Independent, _) => None,
            (_, V::Constant) => Some(Initial::Exact),
            (C::Parameter, _) => Some(Initial::Exact),
            (C::CalculatedParameter, _) | (C::Output, _) | (C::Local, _) => Some(Initial::Calculated),
        }
    }
}

/// The `CoSimulation` element's capability flags.
#[derive(Clone, Debug, PartialEq)]
pub struct CoSimulationCapabilities {
    pub model_identifier: String,
    pub can_handle_variable_communication_step_size: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
}

/// The `ModelExchange` element (FMI 2.0 Model Exchange, offered beside Co-Simulation by the same
/// binary): its capability flags and the continuous states. Every other flag has the writer's fixed
/// value (no execution tool, `completedIntegratorStepNotNeeded`, no directional derivative).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelExchangeCapabilities {
    /// The same `modelIdentifier` as the `CoSimulation` element's: one binary serves both.
    pub model_identifier: String,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    /// The continuous states, in the order of the state vector: `(state, derivative)`, the value
    /// references of the state's variable and of its derivative's (a Real whose `derivative`
    /// attribute names the state, listed in `ModelStructure/Derivatives` in this order).
    pub states: Vec<(u32, u32)>,
}

/// `DefaultExperiment`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// A log category the FMU understands in `fmi2SetDebugLogging`.
#[derive(Clone, Debug, PartialEq)]
pub struct LogCategory {
    pub name: String,
    pub description: String,
}

/// A whole model description, minus the GUID (which is derived from it).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    pub model_name: String,
    pub description: String,
    pub author: String,
    pub version: String,
    /// `copyright` attribute of `fmiModelDescription`.
    pub copyright: String,
    /// `license` attribute of `fmiModelDescription`.
    pub license: String,
    pub generation_tool: String,
    pub co_simulation: CoSimulationCapabilities,
    /// `Some`: the FMU also offers Model Exchange (its `ModelExchange` element, the `derivative`
    /// attributes and `ModelStructure/Derivatives`). `None`: Co-Simulation only.
    pub model_exchange: Option<ModelExchangeCapabilities>,
    pub log_categories: Vec<LogCategory>,
    pub default_experiment: DefaultExperiment,
    pub variables: Vec<ScalarVariable>,
}

impl ModelDescription {
    /// Whether value reference `vr` is a continuous state of Model Exchange.
    pub fn is_continuous_state(&self, vr: u32) -> bool {
        self.model_exchange.iter().flat_map(|me| me.states.iter()).any(|&(s, _)| s == vr)
    }

    /// Whether `v` is one of the knowns an output may depend on: an input, or a continuous state
    /// of Model Exchange.
    pub fn is_output_known(&self, v: &ScalarVariable) -> bool {
        v.causality == Causality::Input || self.is_continuous_state(v.value_reference)
    }

    /// 1-based indices (into `variables`) of every output, ascending.
    pub fn output_indices(&self) -> Vec<usize> {
        self.indices_where(|v| v.causality == Causality::Output)
    }

    /// 1-based indices of the required `InitialUnknowns`: outputs with initial approx or
    /// calculated, and calculated parameters (FMI 2.0, section 2.2.8), and with Model Exchange the
    /// continuous states and their derivatives with initial approx or calculated, ascending.
    pub fn initial_unknown_indices(&self) -> Vec<usize> {
        let me_vrs: Vec<u32> =
            self.model_exchange.iter().flat_map(|me| me.states.iter().flat_map(|&(s, d)| [s, d])).collect();
        self.indices_where(|v| {
            let calculated = matches!(v.effective_initial(), Some(Initial::Approx) | Some(Initial::Calculated));
            match v.causality {
                Causality::Output => calculated,
                Causality::CalculatedParameter => true,
                _ => calculated && self.is_real_with_vr(v, &me_vrs),
            }
        })
    }

    /// 1-based indices of the state derivatives, in the order of the state vector (empty without
    /// Model Exchange).
    pub fn derivative_indices(&self) -> Vec<usize> {
        let real = TypeAttributes::Real { unit: None, min: None, max: None };
        self.model_exchange
            .iter()
            .flat_map(|me| me.states.iter())
            .filter_map(|&(_, d)| self.index_of_value_reference(d, &real))
            .collect()
    }

    fn is_real_with_vr(&self, v: &ScalarVariable, vrs: &[u32]) -> bool {
        matches!(v.attributes, TypeAttributes::Real { .. }) && vrs.contains(&v.value_reference)
    }

    /// The 1-based index of the variable with this value reference and base type.
    pub fn index_of_value_reference(&self, vr: u32, same_type_as: &TypeAttributes) -> Option<usize> {
        self.variables
            .iter()
            .position(|v| {
                v.value_reference == vr && std::mem::discriminant(&v.attributes) == std::mem::discriminant(same_type_as)
            })
            .map(|i| i + 1)
    }

    /// The enumeration types the variables declare, each once, in order of first use.
    pub fn type_definitions(&self) -> Vec<SimpleType> {
        let mut types: Vec<SimpleType> = Vec::new();
        for v in &self.variables {
            if let TypeAttributes::Enumeration { declared_type } = &v.attributes {
                if !types.iter().any(|t| t.name == declared_type.name) {
                    types.push(declared_type.clone());
                }
            }
        }
        types
    }

    fn indices_where(&self, keep: impl Fn(&ScalarVariable) -> bool) -> Vec<usize> {
        self.variables.iter().enumerate().filter(|(_, v)| keep(v)).map(|(i, _)| i + 1).collect()
    }
}
