//! `export_fmi3!`: the `extern "C"` symbols of `fmi3Functions.h` for a model type, each a thin
//! wrapper of its generic function in [`crate::ffi`]. Every function of the header is exported
//! (an importer may look any of them up); those of Scheduled Execution, Configuration Mode,
//! clocks, derivatives, dependencies and the types no variable has return `fmi3Error` (or NULL)
//! with the reason logged, and so do those of Model Exchange for a model without continuous
//! states (and on a Co-Simulation instance). The top of the crate.

/// Produces the C ABI of FMI 3.0 Co-Simulation (and Model Exchange, for a model that declares
/// continuous states) for a [`Model`](fmi2::Model) type, beside the
/// FMI 2.0 one of `fmi2::export_fmi2!` in the same library: `fmi3::export_fmi3!(MyModel);`.
/// Besides the standard functions it exports `fmi3rsModelDescription`, which writes the
/// generated 3.0 `modelDescription.xml` into a caller's buffer (snprintf-style), for the
/// packaging tool.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod __fmi3_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use super::*;
            use ::std::os::raw::c_char;
            use $crate::ctypes::*;
            use $crate::ffi::*;
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                c: fmi3Instance,
                on: fmi3Boolean,
                n: usize,
                cats: *const fmi3String,
            ) -> fmi3Status {
                set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                event_mode_used: fmi3Boolean,
                early_return_allowed: fmi3Boolean,
                required: *const fmi3ValueReference,
                n_required: usize,
                environment: fmi3InstanceEnvironment,
                log: Option<fmi3LogMessageCallback>,
                intermediate: Option<fmi3IntermediateUpdateCallback>,
            ) -> fmi3Instance {
                instantiate_co_simulation::<M>(
                    name,
                    token,
                    resources,
                    visible,
                    logging_on,
                    event_mode_used,
                    early_return_allowed,
                    required,
                    n_required,
                    environment,
                    log,
                    intermediate,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log: Option<fmi3LogMessageCallback>,
            ) -> fmi3Instance {
                instantiate_model_exchange::<M>(name, token, resources, visible, logging_on, environment, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: fmi3String,
                _token: fmi3String,
                _resources: fmi3String,
                _visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log: Option<fmi3LogMessageCallback>,
                _clock_update: Option<fmi3ClockUpdateCallback>,
                _lock: Option<fmi3PreemptionCallback>,
                _unlock: Option<fmi3PreemptionCallback>,
            ) -> fmi3Instance {
                instantiate_other::<M>("fmi3InstantiateScheduledExecution", name, logging_on, environment, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeInstance(c: fmi3Instance) {
                free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                c: fmi3Instance,
                tol_defined: fmi3Boolean,
                tol: f64,
                start: f64,
                stop_defined: fmi3Boolean,
                stop: f64,
            ) -> fmi3Status {
                enter_initialization_mode::<M>(c, tol_defined, tol, start, stop_defined, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: fmi3Instance) -> fmi3Status {
                exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Terminate(c: fmi3Instance) -> fmi3Status {
                terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Reset(c: fmi3Instance) -> fmi3Status {
                reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *mut f64,
                nv: usize,
            ) -> fmi3Status {
                get_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *const f64,
                nv: usize,
            ) -> fmi3Status {
                set_float64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *mut i32,
                nv: usize,
            ) -> fmi3Status {
                get_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *const i32,
                nv: usize,
            ) -> fmi3Status {
                set_int32::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *mut i64,
                nv: usize,
            ) -> fmi3Status {
                get_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *const i64,
                nv: usize,
            ) -> fmi3Status {
                set_int64::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBoolean(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *mut fmi3Boolean,
                nv: usize,
            ) -> fmi3Status {
                get_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBoolean(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *const fmi3Boolean,
                nv: usize,
            ) -> fmi3Status {
                set_boolean::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetString(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *mut fmi3String,
                nv: usize,
            ) -> fmi3Status {
                get_string::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetString(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                v: *const fmi3String,
                nv: usize,
            ) -> fmi3Status {
                set_string::<M>(c, vr, n, v, nv)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut f32,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetFloat32", "Float32", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const f32,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetFloat32", "Float32", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt8(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut i8,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetInt8", "Int8", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt8(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const i8,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetInt8", "Int8", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt8(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut u8,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetUInt8", "UInt8", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt8(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const u8,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetUInt8", "UInt8", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt16(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut i16,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetInt16", "Int16", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt16(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const i16,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetInt16", "Int16", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt16(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut u16,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetUInt16", "UInt16", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt16(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const u16,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetUInt16", "UInt16", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut u32,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetUInt32", "UInt32", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt32(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const u32,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetUInt32", "UInt32", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut u64,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetUInt64", "UInt64", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt64(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const u64,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetUInt64", "UInt64", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _sizes: *mut usize,
                _v: *mut fmi3Binary,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetBinary", "Binary", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _sizes: *const usize,
                _v: *const fmi3Binary,
                _nv: usize,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetBinary", "Binary", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *mut fmi3Clock,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3GetClock", "Clock", true, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: usize,
                _v: *const fmi3Clock,
            ) -> fmi3Status {
                no_such_type::<M>(c, "fmi3SetClock", "Clock", false, vr, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                c: fmi3Instance,
                _vr: fmi3ValueReference,
                _n: *mut usize,
            ) -> fmi3Status {
                unsupported::<M>(
                    c,
                    "fmi3GetNumberOfVariableDependencies",
                    "providesPerElementDependencies is false: the dependencies are those of ModelStructure",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                c: fmi3Instance,
                _dependent: fmi3ValueReference,
                _element_dependent: *mut usize,
                _independents: *mut fmi3ValueReference,
                _element_independents: *mut usize,
                _kinds: *mut fmi3Enum,
                _n: usize,
            ) -> fmi3Status {
                unsupported::<M>(
                    c,
                    "fmi3GetVariableDependencies",
                    "providesPerElementDependencies is false: the dependencies are those of ModelStructure",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFMUState(c: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
                set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                c: fmi3Instance,
                s: fmi3FMUState,
                size: *mut usize,
            ) -> fmi3Status {
                serialized_fmu_state_size::<M>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                c: fmi3Instance,
                s: fmi3FMUState,
                bytes: *mut fmi3Byte,
                size: usize,
            ) -> fmi3Status {
                serialize_fmu_state::<M>(c, s, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                c: fmi3Instance,
                bytes: *const fmi3Byte,
                size: usize,
                s: *mut fmi3FMUState,
            ) -> fmi3Status {
                deserialize_fmu_state::<M>(c, bytes, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                c: fmi3Instance,
                _unknowns: *const fmi3ValueReference,
                _n_unknowns: usize,
                _knowns: *const fmi3ValueReference,
                _n_knowns: usize,
                _seed: *const f64,
                _n_seed: usize,
                _sensitivity: *mut f64,
                _n_sensitivity: usize,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                c: fmi3Instance,
                _unknowns: *const fmi3ValueReference,
                _n_unknowns: usize,
                _knowns: *const fmi3ValueReference,
                _n_knowns: usize,
                _seed: *const f64,
                _n_seed: usize,
                _sensitivity: *mut f64,
                _n_sensitivity: usize,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: fmi3Instance) -> fmi3Status {
                unsupported::<M>(c, "fmi3EnterConfigurationMode", "this FMU has no structural parameters")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: fmi3Instance) -> fmi3Status {
                unsupported::<M>(c, "fmi3ExitConfigurationMode", "this FMU has no structural parameters")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetIntervalDecimal(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _intervals: *mut f64,
                _qualifiers: *mut fmi3Enum,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetIntervalDecimal", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetIntervalFraction(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _counters: *mut u64,
                _resolutions: *mut u64,
                _qualifiers: *mut fmi3Enum,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetIntervalFraction", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetShiftDecimal(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _shifts: *mut f64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetShiftDecimal", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetShiftFraction(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _counters: *mut u64,
                _resolutions: *mut u64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetShiftFraction", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetIntervalDecimal(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _intervals: *const f64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3SetIntervalDecimal", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetIntervalFraction(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _counters: *const u64,
                _resolutions: *const u64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3SetIntervalFraction", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetShiftDecimal(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _shifts: *const f64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3SetShiftDecimal", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetShiftFraction(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _counters: *const u64,
                _resolutions: *const u64,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3SetShiftFraction", "this FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: fmi3Instance) -> fmi3Status {
                unsupported::<M>(c, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                c: fmi3Instance,
                discrete_states_need_update: *mut fmi3Boolean,
                terminate: *mut fmi3Boolean,
                nominals_changed: *mut fmi3Boolean,
                values_changed: *mut fmi3Boolean,
                next_event_time_defined: *mut fmi3Boolean,
                next_event_time: *mut f64,
            ) -> fmi3Status {
                update_discrete_states::<M>(
                    c,
                    discrete_states_need_update,
                    terminate,
                    nominals_changed,
                    values_changed,
                    next_event_time_defined,
                    next_event_time,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterEventMode(c: fmi3Instance) -> fmi3Status {
                enter_event_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: fmi3Instance) -> fmi3Status {
                enter_continuous_time_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
                c: fmi3Instance,
                no_set_prior: fmi3Boolean,
                enter_event_mode: *mut fmi3Boolean,
                terminate: *mut fmi3Boolean,
            ) -> fmi3Status {
                completed_integrator_step::<M>(c, no_set_prior, enter_event_mode, terminate)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetTime(c: fmi3Instance, time: f64) -> fmi3Status {
                set_time::<M>(c, time)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetContinuousStates(c: fmi3Instance, x: *const f64, n: usize) -> fmi3Status {
                set_continuous_states::<M>(c, x, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
                c: fmi3Instance,
                dx: *mut f64,
                n: usize,
            ) -> fmi3Status {
                get_continuous::<M>(c, dx, n, true)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: fmi3Instance, z: *mut f64, n: usize) -> fmi3Status {
                get_event_indicators::<M>(c, z, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
                get_continuous::<M>(c, x, n, false)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
                c: fmi3Instance,
                nominals: *mut f64,
                n: usize,
            ) -> fmi3Status {
                get_nominals::<M>(c, nominals, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                get_number_of::<M>(c, n, false)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: fmi3Instance, n: *mut usize) -> fmi3Status {
                get_number_of::<M>(c, n, true)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
                unsupported::<M>(
                    c,
                    "fmi3EnterStepMode",
                    "hasEventMode is false: fmi3ExitInitializationMode enters Step Mode directly",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(
                c: fmi3Instance,
                _vr: *const fmi3ValueReference,
                _n: usize,
                _orders: *const i32,
                _v: *mut f64,
                _nv: usize,
            ) -> fmi3Status {
                unsupported::<M>(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DoStep(
                c: fmi3Instance,
                t: f64,
                h: f64,
                no_set_prior: fmi3Boolean,
                event_handling_needed: *mut fmi3Boolean,
                terminate_simulation: *mut fmi3Boolean,
                early_return: *mut fmi3Boolean,
                last_successful_time: *mut f64,
            ) -> fmi3Status {
                do_step::<M>(
                    c,
                    t,
                    h,
                    no_set_prior,
                    event_handling_needed,
                    terminate_simulation,
                    early_return,
                    last_successful_time,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(
                c: fmi3Instance,
                _clock: fmi3ValueReference,
                _activation_time: f64,
            ) -> fmi3Status {
                unsupported::<M>(
                    c,
                    "fmi3ActivateModelPartition",
                    "this FMU implements Co-Simulation only, not Scheduled Execution",
                )
            }
            /// Not part of FMI: writes this binary's FMI 3.0 modelDescription.xml into `buf` (at
            /// most `len` bytes, NUL-terminated) and returns the length of the whole text without
            /// the NUL, like snprintf.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3rsModelDescription(buf: *mut c_char, len: usize) -> usize {
                model_description_xml::<M>(buf, len)
            }
        }
    };
}
