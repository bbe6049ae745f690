//! Every kernel in shaders/ parses and validates with naga, assembled exactly as the app
//! assembles it at run time, and every .wgsl file is part of some kernel.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ringsweep::gpu::shaders::{KERNELS, Specialisation, assemble};
use ringsweep::sweep::kernel_types::MAX_SAMPLES_PER_SETUP;

#[test]
fn every_shader_validates_as_assembled() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert!(files.len() >= 2, "found no shaders in {dir}: {files:?}");
    assert!(
        files.iter().any(|f| f == "common"),
        "shaders/common.wgsl is missing"
    );
    let mut validated = 0;
    for file in files.iter().filter(|f| *f != "common") {
        assert!(
            KERNELS.iter().any(|(name, _)| name == file),
            "shaders/{file}.wgsl is not in gpu::shaders::KERNELS"
        );
        // The solve kernel is specialised on the samples per setup and on twist mode:
        // check the extremes of both.
        for (sample_count, twist) in [
            (1, false),
            (3, false),
            (3, true),
            (15, true),
            (MAX_SAMPLES_PER_SETUP as u32, false),
            (MAX_SAMPLES_PER_SETUP as u32, true),
        ] {
            let source = assemble(
                file,
                Specialisation {
                    sample_count,
                    twist,
                    point_contacts: !twist,
                },
            )
            .unwrap();
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{file}: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{file}: {}", e.emit_to_string(&source)));
            assert!(
                module.entry_points.iter().any(|e| e.name == "main"),
                "{file} has no entry point main"
            );
        }
        validated += 1;
    }
    assert_eq!(validated, KERNELS.len(), "every kernel must have its file");
}
