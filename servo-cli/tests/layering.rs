//! The CLI is a shell over the libraries (ARCHITECTURE.md): it never touches the CAS. The
//! numeric contract it reads is `servo_model::Compiled`.

#[test]
fn servo_cli_does_not_depend_on_servo_cas() {
    let root = env!("CARGO_MANIFEST_DIR");
    let manifest = std::fs::read_to_string(format!("{root}/Cargo.toml")).unwrap();
    assert!(
        !manifest.contains("servo-cas"),
        "servo-cli/Cargo.toml names servo-cas"
    );
    for entry in std::fs::read_dir(format!("{root}/src")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            !text.contains("servo_cas"),
            "{} names servo_cas",
            path.display()
        );
    }
}
