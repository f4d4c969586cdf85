//! An output folder whose manifest (`.hexafly-files`) holds arbitrary
//! bytes, beside a file of the user's outside it (and, when the first byte
//! is odd, one inside it), is written again through the staged commit.
//! Whatever the manifest names (paths, `..`, absolute names, hidden names,
//! NUL, non-UTF-8), the user's files survive unchanged; a folder with the
//! user's file inside is refused before any work, a manifest with a line
//! hexafly does not write is refused naming it, and any other folder ends
//! with exactly the new result.
#![no_main]

use hexafly_lab::output::Staged;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = std::env::temp_dir().join(format!("hexafly-fuzz-manifest-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (out, outside) = (root.join("out"), root.join("victim"));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("data.txt"), "theirs").unwrap();
    let inside = data.first().is_some_and(|b| b & 1 == 1);
    if inside {
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
    }
    std::fs::write(out.join(".hexafly-files"), data).unwrap();
    match Staged::begin(&out) {
        Ok(stage) => {
            assert!(!inside, "a folder holding the user's file was accepted");
            std::fs::write(stage.dir().join("table.md"), "new").unwrap();
            stage.commit().unwrap();
            let mut names: Vec<String> =
                std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
            names.sort();
            assert_eq!(names, [".hexafly-files", "table.md"]);
        }
        Err(e) => {
            let e = e.to_string();
            let forged = e.contains("not one hexafly writes") || e.contains("is not UTF-8");
            assert!(inside || forged, "an empty folder with a well-formed manifest is refused: {e}");
        }
    }
    assert_eq!(std::fs::read(outside.join("data.txt")).unwrap(), b"theirs");
    if inside {
        assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    }
    let _ = std::fs::remove_dir_all(&root);
});
