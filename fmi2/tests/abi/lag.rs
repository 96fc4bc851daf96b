//! The toy Model Exchange model of the ABI tests: a first-order lag `x' = (u - x) / T` that
//! declares its one continuous state (shared with the `fmi3` layer's ABI test).

use fmi2::model_description::DefaultExperiment;
use fmi2::{Context, ContinuousState, Model, ModelError, ModelInfo, Variable};
use serde::{Deserialize, Serialize};

#[derive(Clone, Serialize, Deserialize)]
pub struct Lag {
    u: f64,
    t: f64,
    x: f64,
}

/// The run: the state and its time.
#[derive(Clone, Serialize, Deserialize)]
pub struct Run {
    x: f64,
    time: f64,
}

impl Model for Lag {
    type Running = Run;
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "Lag",
            model_identifier: "Lag",
            description: "a first-order lag",
            author: "",
            version: "1",
            copyright: "",
            license: "",
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, step_size: 0.1 },
        }
    }
    fn variables() -> Vec<Variable<Self>> {
        vec![
            Variable::input("u", "the input", None, |s: &Lag| s.u, |s, v| s.u = v),
            Variable::parameter("T", "the time constant", Some("s"), |s: &Lag| s.t, |s, v| s.t = v)
                .range(Some(1e-3), None),
            Variable::output("x", "the state", None, |s: &Lag| s.x).depends_on(&[]),
            Variable::local("der_x", "its derivative", Some("1/s"), |s: &Lag| (s.u - s.x) / s.t)
                .initially_depends_on(&["u"]),
        ]
    }
    fn new() -> Self {
        Lag { u: 1.0, t: 0.5, x: 0.0 }
    }
    fn start(&mut self, ctx: &Context) -> Result<Run, ModelError> {
        Ok(Run { x: 0.0, time: ctx.time() })
    }
    fn preview(&self, ctx: &Context) -> Option<Run> {
        Some(Run { x: 0.0, time: ctx.time() })
    }
    fn initial_outputs(&mut self, preview: Option<&Run>, _ctx: &Context) {
        self.x = preview.map_or(f64::NAN, |r| r.x);
    }
    fn do_step(&mut self, run: &mut Run, _ctx: &Context, h: f64) -> Result<(), ModelError> {
        run.x = self.u + (run.x - self.u) * (-h / self.t).exp();
        run.time += h;
        Ok(())
    }
    fn update_outputs(&mut self, run: &Run, _ctx: &Context) {
        self.x = run.x;
    }
    fn continuous_states() -> &'static [ContinuousState] {
        &[ContinuousState { state: "x", derivative: "der_x", nominal: 2.0 }]
    }
    fn get_continuous_states(&self, run: &Run, x: &mut [f64]) {
        x[0] = run.x;
    }
    fn set_continuous_states(&mut self, run: &mut Run, x: &[f64]) -> Result<(), String> {
        run.x = x[0];
        Ok(())
    }
    fn set_time(&mut self, run: &mut Run, time: f64) {
        run.time = time;
    }
    fn derivatives(&self, _run: &Run, dx: &mut [f64]) {
        dx[0] = (self.u - self.x) / self.t;
    }
}
