//! A driver of a [`Model`] in safe Rust, without the C ABI: the phases the layer runs it through
//! (initialization-mode outputs from the preview engine, [`Model::start`], steps, outputs), with
//! a [`Context`] whose logger reaches no importer. For a model's own tests: it skips the layer's
//! argument checks, state machine and value references.

use crate::logging::Logger;
use crate::model::{Context, Model, ModelError};
use std::ops::{Deref, DerefMut};

/// One model and its engine, driven directly. Derefs to the model, so that a test sets
/// parameters and reads outputs as fields.
#[derive(Clone)]
pub struct Harness<M: Model> {
    pub model: M,
    /// The engine of the run: `Some` after [`Harness::exit_initialization`].
    pub running: Option<M::Running>,
    /// Start time of the run, s.
    pub start_time: f64,
    logger: Logger,
}

impl<M: Model> Harness<M> {
    /// `model` in its configuration phase, at start time 0.
    pub fn new(model: M) -> Self {
        let logger = Logger::new(None, std::ptr::null_mut(), "harness", false);
        Harness { model, running: None, start_time: 0.0, logger }
    }

    /// A context at `time`.
    pub fn context(&self, time: f64) -> Context<'_> {
        Context::new(time, self.start_time, &self.logger)
    }

    /// What `fmi2ExitInitializationMode` at `start_time` does: [`Model::start`], the model
    /// restored on failure. `Err` is the model's message.
    pub fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.start_time = start_time;
        let before = self.model.clone();
        let ctx = Context::new(start_time, start_time, &self.logger);
        match self.model.start(&ctx) {
            Ok(running) => {
                self.running = Some(running);
                Ok(())
            }
            Err(e) => {
                self.model = before;
                Err(e.message().to_string())
            }
        }
    }

    /// What `fmi2DoStep(time, step)` does once the run has started ([`Model::do_step`]); before
    /// [`Harness::exit_initialization`] an [`ModelError::Error`].
    pub fn do_step(&mut self, time: f64, step: f64) -> Result<(), ModelError> {
        let Some(running) = self.running.as_mut() else {
            return Err(ModelError::Error("the harness has not started the run".into()));
        };
        let ctx = Context::new(time, self.start_time, &self.logger);
        self.model.do_step(running, &ctx, step)
    }

    /// What setting tunable parameters does once the run has started, after the caller has
    /// written them into the model at `time`: [`Model::retune`], the model restored to `before`
    /// (the model as it was before the caller wrote them) on failure. Before
    /// [`Harness::exit_initialization`] an [`ModelError::Error`].
    pub fn retune(&mut self, time: f64, before: M) -> Result<(), ModelError> {
        let Some(running) = self.running.as_mut() else {
            return Err(ModelError::Error("the harness has not started the run".into()));
        };
        let ctx = Context::new(time, self.start_time, &self.logger);
        let retuned = self.model.retune(running, &ctx);
        if retuned.is_err() {
            self.model = before;
        }
        retuned
    }

    /// Brings the outputs up to date at `time`: [`Model::update_outputs`] once the run has
    /// started, else [`Model::initial_outputs`] from a fresh [`Model::preview`].
    pub fn outputs_at(&mut self, time: f64) {
        let ctx = Context::new(time, self.start_time, &self.logger);
        match &self.running {
            Some(running) => self.model.update_outputs(running, &ctx),
            None => {
                let preview = self.model.preview(&ctx);
                self.model.initial_outputs(preview.as_ref(), &ctx);
            }
        }
    }

    /// [`Harness::outputs_at`] the start time.
    pub fn update_outputs(&mut self) {
        self.outputs_at(self.start_time);
    }

    /// [`Model::validate_state`] of the model and its engine.
    pub fn validate_state(&self) -> Result<(), String> {
        self.model.validate_state(self.running.as_ref())
    }
}

impl<M: Model> Deref for Harness<M> {
    type Target = M;
    fn deref(&self) -> &M {
        &self.model
    }
}

impl<M: Model> DerefMut for Harness<M> {
    fn deref_mut(&mut self) -> &mut M {
        &mut self.model
    }
}
