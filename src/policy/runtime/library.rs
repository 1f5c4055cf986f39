//! Finding the ONNX Runtime shared library and initialising `ort` from it,
//! once per process (`ort` loads the library dynamically and cannot unload
//! it).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::error::RuntimeError;

/// The ONNX Runtime version `make ort` fetches.
pub const ORT_VERSION: &str = "1.31.1";
/// Where `make ort` puts the library, relative to the crate root.
pub const ORT_FETCHED_PATH: &str = ".ort/libonnxruntime.so.1.31.1";
const LIB_PREFIX: &str = "libonnxruntime.so";

/// The `libonnxruntime.so*` files in `dir`, best first: the plain name, then
/// versioned names, highest version first.
fn libraries_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| {
            n == LIB_PREFIX
                || n.strip_prefix(LIB_PREFIX).is_some_and(|rest| {
                    rest.starts_with('.') && rest[1..].split('.').all(|p| p.parse::<u32>().is_ok())
                })
        })
        .collect();
    let key = |n: &String| -> Vec<u32> {
        n[LIB_PREFIX.len()..]
            .split('.')
            .filter_map(|p| p.parse().ok())
            .collect()
    };
    names.sort_by(|a, b| {
        (a != LIB_PREFIX)
            .cmp(&(b != LIB_PREFIX))
            .then_with(|| key(b).cmp(&key(a)))
    });
    names.into_iter().map(|n| dir.join(n)).collect()
}

/// Finds the ONNX Runtime shared library, in this order:
/// 1. `explicit` (a `--ort-library` flag), which must exist;
/// 2. `ORT_DYLIB_PATH`, which must exist when set and not empty;
/// 3. the project's fetched copy `.ort/libonnxruntime.so.1.31.1` relative to
///    the working directory, then relative to each ancestor of the
///    executable's folder (so `target/release/pedplan` finds `<repo>/.ort/`);
/// 4. `libonnxruntime.so*` beside the executable;
/// 5. `libonnxruntime.so*` in `LD_LIBRARY_PATH`'s folders, `/usr/local/lib`,
///    `/usr/lib`, `/usr/lib/x86_64-linux-gnu`, `/usr/lib64` (the Python
///    wheel ships only the versioned name, hence the glob).
///
/// An error says where it looked and how to fix it.
pub fn resolve_ort_library(explicit: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    if let Some(p) = explicit {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(RuntimeError::LibraryMissing {
                path: p.into(),
                origin: "the --ort-library option".into(),
            })
        };
    }
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(RuntimeError::LibraryMissing {
                path: p,
                origin: "ORT_DYLIB_PATH".into(),
            })
        };
    }
    let mut tried = Vec::new();
    let mut fetched = vec![PathBuf::from(ORT_FETCHED_PATH)];
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf));
    if let Some(dir) = &exe_dir {
        fetched.extend(dir.ancestors().take(5).map(|a| a.join(ORT_FETCHED_PATH)));
    }
    for p in fetched {
        if p.is_file() {
            return Ok(p);
        }
        tried.push(p);
    }
    let mut dirs: Vec<PathBuf> = exe_dir.into_iter().collect();
    if let Some(ld) = std::env::var_os("LD_LIBRARY_PATH") {
        dirs.extend(std::env::split_paths(&ld).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs.extend(
        [
            "/usr/local/lib",
            "/usr/lib",
            "/usr/lib/x86_64-linux-gnu",
            "/usr/lib64",
        ]
        .map(PathBuf::from),
    );
    for dir in dirs {
        if let Some(p) = libraries_in(&dir).into_iter().next() {
            return Ok(p);
        }
        tried.push(dir.join(format!("{LIB_PREFIX}*")));
    }
    Err(RuntimeError::LibraryNotFound { tried })
}

/// The process's ONNX Runtime: the library it came from and its environment.
struct OrtHandle {
    path: PathBuf,
    env: ort::environment::Environment,
}

/// Initialised at most once per process (both `ort`'s dylib handle and its
/// environment are process-global); a failed attempt may be retried.
static ORT: Mutex<Option<OrtHandle>> = Mutex::new(None);

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Loads ONNX Runtime (see [`resolve_ort_library`]) and creates the process's
/// `ort` environment, once; later calls reuse it and return its library path.
/// A later call with an explicit, different library is an error rather than a
/// silent switch (`ort` cannot unload a library). Plain `ort::init` would
/// panic when the library is missing; this returns an error.
pub fn init_ort(explicit: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    let mut guard = ORT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(h) = guard.as_ref() {
        if let Some(req) = explicit
            && !same_file(req, &h.path)
        {
            return Err(RuntimeError::LibraryConflict {
                active: h.path.clone(),
                requested: req.into(),
            });
        }
        return Ok(h.path.clone());
    }
    let path = resolve_ort_library(explicit)?;
    let load_err = |message: String| RuntimeError::LibraryLoad {
        path: path.clone(),
        message,
    };
    let env = ort::init_from(&path)
        .map_err(|e| load_err(e.to_string()))?
        .with_name("pedplan")
        .with_telemetry(false)
        .build()
        .map_err(|e| load_err(e.to_string()))?;
    *guard = Some(OrtHandle {
        path: path.clone(),
        env,
    });
    Ok(path)
}

pub(super) fn ort_environment() -> Option<ort::environment::Environment> {
    ORT.lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .map(|h| h.env.clone())
}
