//! The FMI 2.0 platform an FMU binary is packaged for: the folder under
//! `binaries/`, the library's file name, and the cargo target whose
//! dependency tree the third-party notice lists.

use std::fmt;

/// A platform of the FMI 2.0 standard (section 2.1.6, `binaries/<platform>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    Linux64,
    Linux32,
    Win64,
    Win32,
    Darwin64,
}

impl Platform {
    /// Every platform, in the order of their folder names.
    pub const ALL: [Platform; 5] =
        [Platform::Darwin64, Platform::Linux32, Platform::Linux64, Platform::Win32, Platform::Win64];

    /// The platform this program was compiled for (the host it runs on), if
    /// FMI 2.0 names it.
    pub fn host() -> Option<Platform> {
        let wide = cfg!(target_pointer_width = "64");
        if cfg!(target_os = "linux") {
            Some(if wide { Platform::Linux64 } else { Platform::Linux32 })
        } else if cfg!(target_os = "windows") {
            Some(if wide { Platform::Win64 } else { Platform::Win32 })
        } else if cfg!(target_os = "macos") && wide {
            Some(Platform::Darwin64)
        } else {
            None
        }
    }

    /// The platform of the folder name `name` (`linux64`, `win64`, ...).
    pub fn from_name(name: &str) -> Option<Platform> {
        Platform::ALL.into_iter().find(|p| p.folder() == name)
    }

    /// The platform that binaries built for the cargo target `triple` run on.
    pub fn from_triple(triple: &str) -> Option<Platform> {
        let arch = triple.split('-').next().unwrap_or("");
        let wide = match arch {
            "x86_64" | "aarch64" | "arm64" => true,
            "i686" | "i586" | "i386" | "x86" => false,
            _ => return None,
        };
        if triple.contains("-linux-") {
            Some(if wide { Platform::Linux64 } else { Platform::Linux32 })
        } else if triple.contains("-windows-") {
            Some(if wide { Platform::Win64 } else { Platform::Win32 })
        } else if triple.contains("-apple-darwin") && wide {
            Some(Platform::Darwin64)
        } else {
            None
        }
    }

    /// The folder under `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Linux32 => "linux32",
            Platform::Win64 => "win64",
            Platform::Win32 => "win32",
            Platform::Darwin64 => "darwin64",
        }
    }

    /// The dynamic library's suffix, without the dot.
    pub fn suffix(self) -> &'static str {
        match self {
            Platform::Linux64 | Platform::Linux32 => "so",
            Platform::Win64 | Platform::Win32 => "dll",
            Platform::Darwin64 => "dylib",
        }
    }

    /// The file cargo writes for a `cdylib` whose `[lib] name` is `lib_name`.
    pub fn cargo_library(self, lib_name: &str) -> String {
        match self {
            Platform::Win64 | Platform::Win32 => format!("{lib_name}.dll"),
            _ => format!("lib{lib_name}.{}", self.suffix()),
        }
    }

    /// The binary's path inside the `.fmu`.
    pub fn fmu_binary(self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}.{}", self.folder(), self.suffix())
    }
}

/// The FMI 3.0 platform tuple (`<arch>-<sys>`, standard section 2.5.1.1: `x86_64-linux`,
/// `aarch64-darwin`, `x86-windows`, ...) of binaries built for the cargo target `triple`, if
/// FMI 3.0 names it. Unlike FMI 2.0's `darwin64`, it tells the architectures apart.
pub fn fmi3_tuple(triple: &str) -> Option<String> {
    let arch = match triple.split('-').next().unwrap_or("") {
        "x86_64" => "x86_64",
        "aarch64" | "arm64" => "aarch64",
        "i686" | "i586" | "i386" | "x86" => "x86",
        _ => return None,
    };
    let sys = if triple.contains("-linux") {
        "linux"
    } else if triple.contains("-windows") {
        "windows"
    } else if triple.contains("-apple-darwin") {
        "darwin"
    } else {
        return None;
    };
    Some(format!("{arch}-{sys}"))
}

impl fmt::Display for Platform {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.folder())
    }
}

/// The cargo target this program was compiled for, from its `cfg`, if it is
/// one of the usual desktop targets.
pub fn host_triple() -> Option<String> {
    let arch = match std::env::consts::ARCH {
        "x86" => "i686",
        a => a,
    };
    let rest = if cfg!(target_os = "linux") {
        if cfg!(target_env = "musl") {
            "unknown-linux-musl"
        } else {
            "unknown-linux-gnu"
        }
    } else if cfg!(target_os = "windows") {
        if cfg!(target_env = "gnu") {
            "pc-windows-gnu"
        } else {
            "pc-windows-msvc"
        }
    } else if cfg!(target_os = "macos") {
        "apple-darwin"
    } else {
        return None;
    };
    Some(format!("{arch}-{rest}"))
}

/// `triple` without the glibc version that cargo-zigbuild accepts as a
/// suffix (`x86_64-unknown-linux-gnu.2.17` -> `x86_64-unknown-linux-gnu`):
/// the target cargo itself knows.
pub fn cargo_triple(triple: &str) -> &str {
    match triple.split_once('.') {
        Some((base, version)) if version.split('.').all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit())) => {
            base
        }
        _ => triple,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmi3_tuples() {
        for (triple, tuple) in [
            ("x86_64-unknown-linux-gnu", Some("x86_64-linux")),
            ("x86_64-unknown-linux-gnu.2.17", Some("x86_64-linux")),
            ("aarch64-apple-darwin", Some("aarch64-darwin")),
            ("x86_64-apple-darwin", Some("x86_64-darwin")),
            ("x86_64-pc-windows-msvc", Some("x86_64-windows")),
            ("i686-pc-windows-gnu", Some("x86-windows")),
            ("riscv64gc-unknown-linux-gnu", None),
        ] {
            assert_eq!(fmi3_tuple(triple).as_deref(), tuple, "{triple}");
        }
    }

    #[test]
    fn folders_and_library_names_follow_the_standard_and_cargo() {
        assert_eq!(Platform::Linux64.fmu_binary("M"), "binaries/linux64/M.so");
        assert_eq!(Platform::Win64.fmu_binary("M"), "binaries/win64/M.dll");
        assert_eq!(Platform::Darwin64.fmu_binary("M"), "binaries/darwin64/M.dylib");
        assert_eq!(Platform::Linux64.cargo_library("m"), "libm.so");
        assert_eq!(Platform::Win32.cargo_library("m"), "m.dll");
        assert_eq!(Platform::Darwin64.cargo_library("m"), "libm.dylib");
        for p in Platform::ALL {
            assert_eq!(Platform::from_name(p.folder()), Some(p));
        }
        assert_eq!(Platform::from_name("linux-x86_64"), None);
    }

    #[test]
    fn targets_map_to_their_platform() {
        let cases = [
            ("x86_64-unknown-linux-gnu", Some(Platform::Linux64)),
            ("x86_64-unknown-linux-gnu.2.17", Some(Platform::Linux64)),
            ("i686-unknown-linux-gnu", Some(Platform::Linux32)),
            ("x86_64-pc-windows-msvc", Some(Platform::Win64)),
            ("i686-pc-windows-gnu", Some(Platform::Win32)),
            ("aarch64-apple-darwin", Some(Platform::Darwin64)),
            ("x86_64-apple-darwin", Some(Platform::Darwin64)),
            ("wasm32-unknown-unknown", None),
        ];
        for (triple, platform) in cases {
            assert_eq!(Platform::from_triple(triple), platform, "{triple}");
        }
    }

    #[test]
    fn the_host_is_its_own_target() {
        if let (Some(host), Some(triple)) = (Platform::host(), host_triple()) {
            assert_eq!(Platform::from_triple(&triple), Some(host), "{triple}");
        }
        if cfg!(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu")) {
            assert_eq!(Platform::host(), Some(Platform::Linux64));
            assert_eq!(host_triple().as_deref(), Some("x86_64-unknown-linux-gnu"));
        }
    }

    #[test]
    fn the_glibc_suffix_is_dropped_for_cargo() {
        assert_eq!(cargo_triple("x86_64-unknown-linux-gnu.2.17"), "x86_64-unknown-linux-gnu");
        assert_eq!(cargo_triple("x86_64-unknown-linux-gnu"), "x86_64-unknown-linux-gnu");
        assert_eq!(cargo_triple("thumbv7em-none-eabihf"), "thumbv7em-none-eabihf");
    }
}
