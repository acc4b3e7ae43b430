//! The policy shape the library is built for: `ACC_HIDDEN=H` (both hidden layers, default 16).

use std::{env, fs, path::PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=ACC_HIDDEN");
    let h: usize = match env::var("ACC_HIDDEN") {
        Err(_) => 16,
        Ok(v) => v.parse().unwrap_or_else(|_| panic!("ACC_HIDDEN={v}: expected a width such as 16, 64 or 256")),
    };
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    fs::write(out.join("shape.rs"), format!("/// Hidden widths this build serves.\npub const H1: usize = {h};\n/// Second hidden width.\npub const H2: usize = {h};\n")).unwrap();
}
