//! What the CLI's end-to-end tests share: running `cumulus`, scratch folders, the GPU skip.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `cumulus` with `args` from the repository root.
pub fn cumulus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cumulus"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("cumulus runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh, empty directory under the target dir for one test's outputs.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `CUMULUS_SKIP_GPU_TESTS=1`: the machine has no adapter at all.
pub fn gpu_tests_skipped() -> bool {
    std::env::var("CUMULUS_SKIP_GPU_TESTS").as_deref() == Ok("1")
}
