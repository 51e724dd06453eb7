//! The committed header `include/flexjoint.h` is what cbindgen generates from `src/lib.rs`:
//! this test fails when it is stale. `FLEXJOINT_BLESS=1 cargo test -p flexjoint-c --test header`
//! writes it.

use std::path::Path;

#[test]
fn committed_header_is_current() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let path = crate_dir.join("include/flexjoint.h");
    if std::env::var_os("FLEXJOINT_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/flexjoint.h is stale: regenerate it with FLEXJOINT_BLESS=1 cargo test -p flexjoint-c --test header"
    );
}
