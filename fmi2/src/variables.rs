//! The declaration of a model's variables, with the functions that read and
//! write them. The same list drives value-reference dispatch in the binary and
//! the `ModelVariables` of the generated description.

use model_description::{Causality, Initial, SimpleType, Variability};

/// How a variable is read and written, by base type.
pub enum Access<M> {
    Real {
        unit: Option<&'static str>,
        min: Option<f64>,
        max: Option<f64>,
        get: fn(&M) -> f64,
        set: Option<fn(&mut M, f64)>,
    },
    Integer {
        min: Option<i32>,
        max: Option<i32>,
        get: fn(&M) -> i32,
        set: Option<fn(&mut M, i32)>,
        /// `Some`: an FMI `Enumeration` of this declared type (still read and written with
        /// `fmi2GetInteger`/`fmi2SetInteger`); a value that is not one of its items is refused.
        enumeration: Option<SimpleType>,
    },
    Boolean {
        get: fn(&M) -> bool,
        set: Option<fn(&mut M, bool)>,
    },
    String {
        get: fn(&M) -> String,
        /// May reject a value (a message saying why) before anything changes.
        set: Option<StringSetter<M>>,
    },
}

/// Setter of a String variable: may reject a value, with a message saying why.
pub type StringSetter<M> = fn(&mut M, &str) -> Result<(), String>;

/// The four FMI base types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    Real,
    Integer,
    Boolean,
    String,
}

impl BaseType {
    pub fn name(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

/// One scalar variable of model `M`.
pub struct Variable<M> {
    pub name: &'static str,
    pub description: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub access: Access<M>,
    /// For outputs: names of the inputs it depends on directly (`None`: all).
    pub depends_on: Option<Vec<&'static str>>,
    /// For outputs: names of the inputs it depends on in initialization mode, when they differ
    /// from `depends_on` (`None`: the same as `depends_on`).
    pub initially_depends_on: Option<Vec<&'static str>>,
    /// For outputs of a model with continuous states: names of the states it reads (Model
    /// Exchange's other knowns), listed with `depends_on` among its `Outputs` dependencies.
    pub reads_states: Vec<&'static str>,
    /// For Real parameters and inputs: a check beyond `min` and `max` that a value must pass where
    /// it is set ([`Variable::accepting`]); `Err` says why it is refused.
    pub accepts: Option<RealCheck>,
}

/// A check of a Real value beyond its declared range: `Err` says why the value is refused.
pub type RealCheck = fn(f64) -> Result<(), String>;

impl<M> Variable<M> {
    fn new(
        name: &'static str,
        description: &'static str,
        causality: Causality,
        variability: Variability,
        access: Access<M>,
    ) -> Self {
        Variable {
            name,
            description,
            causality,
            variability,
            initial: None,
            access,
            depends_on: None,
            initially_depends_on: None,
            reads_states: Vec::new(),
            accepts: None,
        }
    }

    /// A fixed Real parameter (settable until `fmi2ExitInitializationMode`).
    pub fn parameter(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
        get: fn(&M) -> f64,
        set: fn(&mut M, f64),
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Access::Real { unit, min: None, max: None, get, set: Some(set) },
        )
    }

    /// A fixed Integer parameter.
    pub fn integer_parameter(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> i32,
        set: fn(&mut M, i32),
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Access::Integer { min: None, max: None, get, set: Some(set), enumeration: None },
        )
    }

    /// A fixed Enumeration parameter of the declared type `declared_type`: set with
    /// `fmi2SetInteger` to one of the items' values, anything else is refused.
    pub fn enumeration_parameter(
        name: &'static str,
        description: &'static str,
        declared_type: SimpleType,
        get: fn(&M) -> i32,
        set: fn(&mut M, i32),
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            Access::Integer { min: None, max: None, get, set: Some(set), enumeration: Some(declared_type) },
        )
    }

    /// A Real calculated parameter (`initial = "calculated"`, no start value): a value the model
    /// derives from its parameters, readable from initialization mode on.
    pub fn calculated_parameter(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
        get: fn(&M) -> f64,
    ) -> Self {
        let mut v = Self::new(
            name,
            description,
            Causality::CalculatedParameter,
            Variability::Fixed,
            Access::Real { unit, min: None, max: None, get, set: None },
        );
        v.initial = Some(Initial::Calculated);
        // An initial unknown computed from the parameters alone (the description adds them).
        v.initially_depends_on = Some(Vec::new());
        v
    }

    /// A fixed String parameter; `set` may reject a value.
    pub fn string_parameter(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> String,
        set: fn(&mut M, &str) -> Result<(), String>,
    ) -> Self {
        Self::new(name, description, Causality::Parameter, Variability::Fixed, Access::String { get, set: Some(set) })
    }

    /// A fixed Boolean parameter.
    pub fn boolean_parameter(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> bool,
        set: fn(&mut M, bool),
    ) -> Self {
        Self::new(name, description, Causality::Parameter, Variability::Fixed, Access::Boolean { get, set: Some(set) })
    }

    /// A read-only discrete Integer local variable (a counter or a diagnostic a user may read).
    pub fn integer_local(name: &'static str, description: &'static str, get: fn(&M) -> i32) -> Self {
        Self::new(
            name,
            description,
            Causality::Local,
            Variability::Discrete,
            Access::Integer { min: None, max: None, get, set: None, enumeration: None },
        )
    }

    /// A discrete Integer input: a value that changes only at communication points (a count, an
    /// index), set with `fmi2SetInteger`.
    pub fn integer_input(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> i32,
        set: fn(&mut M, i32),
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Input,
            Variability::Discrete,
            Access::Integer { min: None, max: None, get, set: Some(set), enumeration: None },
        )
    }

    /// A discrete Integer output: a value that changes only at communication points (a count, an
    /// index), read with `fmi2GetInteger`.
    pub fn integer_output(name: &'static str, description: &'static str, get: fn(&M) -> i32) -> Self {
        Self::new(
            name,
            description,
            Causality::Output,
            Variability::Discrete,
            Access::Integer { min: None, max: None, get, set: None, enumeration: None },
        )
    }

    /// A discrete Boolean output: a flag that changes only at communication points, read with
    /// `fmi2GetBoolean`.
    pub fn boolean_output(name: &'static str, description: &'static str, get: fn(&M) -> bool) -> Self {
        Self::new(name, description, Causality::Output, Variability::Discrete, Access::Boolean { get, set: None })
    }

    /// A continuous Real input.
    pub fn input(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
        get: fn(&M) -> f64,
        set: fn(&mut M, f64),
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Input,
            Variability::Continuous,
            Access::Real { unit, min: None, max: None, get, set: Some(set) },
        )
    }

    /// A continuous Real local variable, read-only (Model Exchange: a state derivative).
    pub fn local(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
        get: fn(&M) -> f64,
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Local,
            Variability::Continuous,
            Access::Real { unit, min: None, max: None, get, set: None },
        )
    }

    /// A continuous Real output.
    pub fn output(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
        get: fn(&M) -> f64,
    ) -> Self {
        Self::new(
            name,
            description,
            Causality::Output,
            Variability::Continuous,
            Access::Real { unit, min: None, max: None, get, set: None },
        )
    }

    /// Allowed range of a Real or Integer variable (inclusive, as in FMI).
    pub fn range(mut self, lo: Option<f64>, hi: Option<f64>) -> Self {
        self.set_range(lo, hi);
        self
    }

    /// [`Variable::range`] in place (to narrow a range declared elsewhere).
    pub fn set_range(&mut self, lo: Option<f64>, hi: Option<f64>) {
        match &mut self.access {
            Access::Real { min, max, .. } => {
                *min = lo;
                *max = hi;
            }
            Access::Integer { enumeration: Some(_), .. } => {
                panic!("variable '{}': an enumeration's range is its items", self.name)
            }
            Access::Integer { min, max, .. } => {
                *min = lo.map(|x| x as i32);
                *max = hi.map(|x| x as i32);
            }
            _ => panic!("variable '{}': only Real and Integer variables have a range", self.name),
        }
    }

    /// Refuses, where it is set (`fmi2SetReal`) and in restored FMU states, every value of this Real
    /// variable that `check` refuses, besides those outside its declared range: a value the range
    /// of the description cannot exclude (a parameter whose 0 means "derived" and whose other
    /// values must be at least some minimum). The message of `check` is logged with the refusal.
    pub fn accepting(mut self, check: RealCheck) -> Self {
        assert!(
            matches!(self.access, Access::Real { .. }),
            "variable '{}': only a Real variable takes a check",
            self.name
        );
        self.accepts = Some(check);
        self
    }

    /// Declares a parameter tunable (settable between steps).
    pub fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    /// Declares the inputs this output depends on directly (empty: none).
    pub fn depends_on(mut self, inputs: &[&'static str]) -> Self {
        self.depends_on = Some(inputs.to_vec());
        self
    }

    /// Declares the continuous states (`Model::continuous_states`) this output reads: with
    /// the inputs of [`Variable::depends_on`], what its value is a function of under Model Exchange
    /// (the standard's knowns: inputs and continuous states). Not a dependency in initialization
    /// mode, where the states are unknowns themselves.
    pub fn reads_states(mut self, states: &[&'static str]) -> Self {
        self.reads_states = states.to_vec();
        self
    }

    /// Declares the inputs this output depends on in initialization mode, where they differ from
    /// those of [`Variable::depends_on`] (a unit whose outputs answer its inputs one step later
    /// still shows, in initialization mode, what it computes from the inputs set then).
    pub fn initially_depends_on(mut self, inputs: &[&'static str]) -> Self {
        self.initially_depends_on = Some(inputs.to_vec());
        self
    }

    /// The inputs this output depends on in initialization mode (`None`: all).
    pub fn initial_dependencies(&self) -> Option<&[&'static str]> {
        self.initially_depends_on.as_deref().or(self.depends_on.as_deref())
    }

    pub fn base_type(&self) -> BaseType {
        match self.access {
            Access::Real { .. } => BaseType::Real,
            Access::Integer { .. } => BaseType::Integer,
            Access::Boolean { .. } => BaseType::Boolean,
            Access::String { .. } => BaseType::String,
        }
    }

    /// Whether the standard lets the importer set it before initialization
    /// is done (instantiated and initialization mode).
    pub fn settable_before_init(&self) -> bool {
        self.causality == Causality::Input
            || (self.variability != Variability::Constant && matches!(self.causality, Causality::Parameter))
    }

    /// Whether the importer may set it once the FMU is initialized.
    pub fn settable_after_init(&self) -> bool {
        self.causality == Causality::Input
            || (self.causality == Causality::Parameter && self.variability == Variability::Tunable)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_inputs_and_outputs_are_discrete_and_only_inputs_are_settable() {
        let input = Variable::<i32>::integer_input("n_in", "a count set by the importer", |m| *m, |m, v| *m = v);
        let output = Variable::<i32>::integer_output("n_out", "a count the model reports", |m| *m);
        assert_eq!((input.causality, input.variability), (Causality::Input, Variability::Discrete));
        assert_eq!((output.causality, output.variability), (Causality::Output, Variability::Discrete));
        assert_eq!((input.base_type(), output.base_type()), (BaseType::Integer, BaseType::Integer));
        assert!(input.settable_before_init() && input.settable_after_init());
        assert!(!output.settable_before_init() && !output.settable_after_init());
        let mut m = 0;
        match (&input.access, &output.access) {
            (Access::Integer { set: Some(set), .. }, Access::Integer { get, set: None, .. }) => {
                set(&mut m, 7);
                assert_eq!(get(&m), 7);
            }
            _ => panic!("integer access expected"),
        }
    }
}
