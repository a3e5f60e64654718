//! Links the executable with packed relative relocations (DT_RELR) where
//! the C library loads them: glibc 2.36 and later (Ubuntu 24.04 for Jazzy,
//! Debian 12). The binary carries about 80,000 relative relocations; as
//! classic RELA entries they are 1.9 MB that the loader reads at every start
//! and that then stay resident, packed they take a few kilobytes
//! (docs/decisions/0016-node-memory.md). Older glibc (Ubuntu 22.04
//! for Humble) cannot load such a binary, so it is linked the classic way
//! there; `MINI_DECISION_RELR=0` opts out anywhere.

use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=MINI_DECISION_RELR");
    let var = |k: &str| std::env::var(k).unwrap_or_default();
    // Only a native build can ask the C library it will run on.
    let native = var("TARGET") == var("HOST") && var("TARGET").ends_with("-linux-gnu");
    if native && var("MINI_DECISION_RELR") != "0" && glibc().is_some_and(|v| v >= (2, 36)) {
        println!("cargo:rustc-link-arg-bins=-Wl,-z,pack-relative-relocs");
    }
}

/// The build machine's glibc version, from `getconf GNU_LIBC_VERSION`
/// ("glibc 2.36").
fn glibc() -> Option<(u32, u32)> {
    let out = Command::new("getconf")
        .arg("GNU_LIBC_VERSION")
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let mut v = text.split_whitespace().nth(1)?.split('.');
    Some((v.next()?.parse().ok()?, v.next()?.parse().ok()?))
}
