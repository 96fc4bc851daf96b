//! Loading a packaged FMU through its C ABI, as an importer does: the
//! shared library is taken out of the `.fmu` archive and `dlopen`ed; the
//! GUID comes from the archive's `modelDescription.xml`.

use fmi2::ctypes::{fmi2CallbackFunctions, fmi2Component, fmi2Status};
use std::ffi::{c_char, c_int, CString};
use std::io::Read;
use std::path::{Path, PathBuf};

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const fmi2CallbackFunctions,
    c_int,
    c_int,
) -> fmi2Component;
type Simple = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type Setup = unsafe extern "C" fn(fmi2Component, c_int, f64, f64, c_int, f64) -> fmi2Status;
type SetReal = unsafe extern "C" fn(fmi2Component, *const u32, usize, *const f64) -> fmi2Status;
type GetReal = unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut f64) -> fmi2Status;
type SetInteger = unsafe extern "C" fn(fmi2Component, *const u32, usize, *const c_int) -> fmi2Status;
type GetInteger = unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut c_int) -> fmi2Status;
type DoStep = unsafe extern "C" fn(fmi2Component, f64, f64, c_int) -> fmi2Status;
type Free = unsafe extern "C" fn(fmi2Component);

/// A packaged FMU: its library loaded, its variables by name.
pub struct PackagedFmu {
    _dir: PathBuf,
    lib: libloading::Library,
    pub guid: String,
    /// (name, value reference) of every variable.
    pub variables: Vec<(String, u32)>,
}

impl PackagedFmu {
    /// Extracts `fmu` into a private temporary folder and loads its binary.
    pub fn load(fmu: &Path) -> Result<Self, String> {
        let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| e.to_string())?;
        let mut xml = String::new();
        zip.by_name("modelDescription.xml")
            .map_err(|e| e.to_string())?
            .read_to_string(&mut xml)
            .map_err(|e| e.to_string())?;
        let md = fmi2::model_description::from_xml(&xml)?;
        let (guid, identifier) = (md.guid, md.description.co_simulation.model_identifier);
        let variables = md.description.variables.into_iter().map(|v| (v.name, v.value_reference)).collect();
        let dir = std::env::temp_dir().join(format!("fmu-{}-{}", identifier, std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let so = dir.join(format!("{identifier}.so"));
        let mut bytes = Vec::new();
        zip.by_name(&format!("binaries/linux64/{identifier}.so"))
            .map_err(|e| e.to_string())?
            .read_to_end(&mut bytes)
            .map_err(|e| e.to_string())?;
        std::fs::write(&so, bytes).map_err(|e| e.to_string())?;
        // SAFETY: an FMU library has no load-time side effects beyond Rust's own.
        let lib = unsafe { libloading::Library::new(&so) }.map_err(|e| e.to_string())?;
        Ok(PackagedFmu { _dir: dir, lib, guid, variables })
    }

    /// True when the model description declares a variable of that name.
    pub fn has(&self, name: &str) -> bool {
        self.variables.iter().any(|(n, _)| n == name)
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.variables
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, vr)| *vr)
            .unwrap_or_else(|| panic!("no variable {name}"))
    }

    fn symbol<T: Copy>(&self, name: &str) -> T {
        // SAFETY: the types above are the FMI 2.0 signatures of these symbols.
        unsafe { *self.lib.get::<T>(name.as_bytes()).unwrap_or_else(|e| panic!("{name}: {e}")) }
    }

    /// A new instance, initialized with `parameters` and `integers`.
    pub fn instance(&self, parameters: &[(&str, f64)], integers: &[(&str, i32)]) -> Instance<'_> {
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        let guid = CString::new(self.guid.clone()).unwrap();
        let instantiate: Instantiate = self.symbol("fmi2Instantiate");
        // SAFETY: all strings are NUL-terminated; callbacks outlive the instance.
        let c = unsafe { instantiate(c"bench".as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &*callbacks, 0, 0) };
        assert!(!c.is_null(), "instantiation failed");
        let inst = Instance {
            fmu: self,
            c,
            _callbacks: callbacks,
            time: 0.0,
            do_step: self.symbol("fmi2DoStep"),
            set_real: self.symbol("fmi2SetReal"),
            get_real: self.symbol("fmi2GetReal"),
            get_integer: self.symbol("fmi2GetInteger"),
            set_integer: self.symbol("fmi2SetInteger"),
        };
        let setup: Setup = self.symbol("fmi2SetupExperiment");
        let enter: Simple = self.symbol("fmi2EnterInitializationMode");
        let exit: Simple = self.symbol("fmi2ExitInitializationMode");
        let set_integer: SetInteger = self.symbol("fmi2SetInteger");
        unsafe {
            assert_eq!(setup(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
            for (name, value) in parameters {
                inst.set(name, *value);
            }
            for (name, value) in integers {
                assert_eq!(set_integer(c, &self.vr(name), 1, value), fmi2Status::OK);
            }
            assert_eq!(enter(c), fmi2Status::OK);
            assert_eq!(exit(c), fmi2Status::OK);
        }
        inst
    }
}

/// One instance of a [`PackagedFmu`].
pub struct Instance<'a> {
    fmu: &'a PackagedFmu,
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    pub time: f64,
    do_step: DoStep,
    set_real: SetReal,
    get_real: GetReal,
    get_integer: GetInteger,
    set_integer: SetInteger,
}

impl Instance<'_> {
    pub fn set(&self, name: &str, value: f64) {
        let vr = self.fmu.vr(name);
        assert_eq!(unsafe { (self.set_real)(self.c, &vr, 1, &value) }, fmi2Status::OK, "set {name}");
    }

    pub fn get(&self, name: &str) -> f64 {
        let vr = self.fmu.vr(name);
        let mut value = 0.0;
        assert_eq!(unsafe { (self.get_real)(self.c, &vr, 1, &mut value) }, fmi2Status::OK, "get {name}");
        value
    }

    /// Reads an Integer variable by name.
    pub fn get_integer(&self, name: &str) -> i32 {
        let vr = self.fmu.vr(name);
        let mut value = 0;
        assert_eq!(unsafe { (self.get_integer)(self.c, &vr, 1, &mut value) }, fmi2Status::OK, "get {name}");
        value
    }

    /// Sets an Integer variable by name.
    pub fn set_integer(&self, name: &str, value: i32) {
        let vr = self.fmu.vr(name);
        assert_eq!(unsafe { (self.set_integer)(self.c, &vr, 1, &value) }, fmi2Status::OK, "set {name}");
    }

    /// Sets Real variables by value reference.
    #[inline]
    pub fn set_many(&self, vrs: &[u32], values: &[f64]) {
        assert_eq!(unsafe { (self.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }, fmi2Status::OK);
    }

    /// Reads Real variables by value reference.
    #[inline]
    pub fn get_many(&self, vrs: &[u32], values: &mut [f64]) {
        assert_eq!(unsafe { (self.get_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) }, fmi2Status::OK);
    }

    /// One `fmi2DoStep` of `h` seconds.
    #[inline]
    pub fn step(&mut self, h: f64) {
        let status = unsafe { (self.do_step)(self.c, self.time, h, 1) };
        assert_eq!(status, fmi2Status::OK, "fmi2DoStep at t = {}", self.time);
        self.time += h;
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        let free: Free = self.fmu.symbol("fmi2FreeInstance");
        unsafe { free(self.c) };
    }
}
