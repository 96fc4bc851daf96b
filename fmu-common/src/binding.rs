//! How the vehicle FMUs bind a variable to their storage ([`bind!`](crate::bind)) and describe
//! themselves ([`model_info`]): written once here, used by every FMU.

use fmi2::model_description::DefaultExperiment;
use fmi2::ModelInfo;

/// Completes a variable declaration with its accessors, from one expression of the model: the
/// `get` (and `set`) functions the binary calls and the description's start value come from it.
///
/// - `bind!(Variable::input("x", "Fed-back x", m), |s: Self| &mut s.feedback.x)`: a place (a
///   field path, indexing allowed) read and written: `|s: &Self| s.feedback.x` and
///   `|s: &mut Self, v| s.feedback.x = v` are appended to the arguments;
/// - `bind!(Variable::output("x", "Estimated x", m), |s: Self| s.out.x)`: a value only read
///   (any expression of `s`): `|s: &Self| s.out.x` is appended;
/// - `bind!(fmu_common::THETA0.bind(), |s: Self| &mut s.initial.theta0)`: the same for a method
///   that takes the accessors, such as [`RealParam::bind`](crate::RealParam::bind).
#[macro_export]
macro_rules! bind {
    ($($f:ident)::+ ($($arg:expr),* $(,)?), |$s:ident : $model:ty| &mut $place:expr) => {
        $($f)::+($($arg,)* |$s: &$model| $place, |$s: &mut $model, v| $place = v)
    };
    ($($f:ident)::+ ($($arg:expr),* $(,)?), |$s:ident : $model:ty| $value:expr) => {
        $($f)::+($($arg,)* |$s: &$model| $value)
    };
    ($($r:ident)::+ . $method:ident ($($arg:expr),* $(,)?), |$s:ident : $model:ty| &mut $place:expr) => {
        $($r)::+.$method($($arg,)* |$s: &$model| $place, |$s: &mut $model, v| $place = v)
    };
}

/// The author of the vehicle FMUs.
pub const AUTHOR: &str = "tracked-fmus developers";

/// The default experiment of the vehicle FMUs: 10 s at the 1 ms step of the paper's loop.
pub const DEFAULT_EXPERIMENT: DefaultExperiment =
    DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 1e-3 };

/// The [`ModelInfo`] of a vehicle FMU: `identifier` is its model name and its model identifier;
/// author, version (the workspace's, which every FMU crate takes), copyright, licence and
/// default experiment are those of every FMU of the workspace.
pub fn model_info(identifier: &'static str, description: &'static str) -> ModelInfo {
    ModelInfo {
        model_name: identifier,
        model_identifier: identifier,
        description,
        author: AUTHOR,
        version: env!("CARGO_PKG_VERSION"),
        copyright: fmi2::COPYRIGHT,
        license: fmi2::LICENSE,
        default_experiment: DEFAULT_EXPERIMENT,
    }
}

#[cfg(test)]
mod tests {
    use fmi2::variables::Access;
    use fmi2::Variable;

    #[derive(Default)]
    struct M {
        x: [f64; 2],
        on: bool,
    }

    #[test]
    fn a_place_is_read_and_written_and_a_value_only_read() {
        let place = crate::bind!(Variable::input("x1", "second x", None), |s: M| &mut s.x[1]);
        let value = crate::bind!(Variable::output("sum", "x0 + x1", None), |s: M| s.x[0] + s.x[1]);
        let flag = crate::bind!(Variable::boolean_parameter("on", "a switch"), |s: M| &mut s.on);
        let decl = crate::THETA0;
        let shared = crate::bind!(decl.bind(), |s: M| &mut s.x[0]);
        let mut m = M::default();
        let (Access::Real { set: Some(set), .. }, Access::Real { set: Some(set0), .. }) =
            (&place.access, &shared.access)
        else {
            panic!("Real inputs and parameters are settable")
        };
        set(&mut m, 2.0);
        set0(&mut m, 0.5);
        assert_eq!(m.x, [0.5, 2.0]);
        let Access::Real { get, set: None, .. } = &value.access else { panic!("an output is only read") };
        assert_eq!(get(&m), 2.5);
        let Access::Boolean { set: Some(switch), get } = &flag.access else { panic!("a Boolean parameter") };
        switch(&mut m, true);
        assert!(get(&m) && m.on);
        assert_eq!(shared.name, "theta0");
    }

    #[test]
    fn model_info_names_the_model_by_its_identifier() {
        let info = super::model_info("Thing", "a thing");
        assert_eq!((info.model_name, info.model_identifier, info.description), ("Thing", "Thing", "a thing"));
        assert_eq!(info.version, env!("CARGO_PKG_VERSION"));
    }
}
