//! A registered temporary folder is removed even while another thread keeps creating
//! files in it: the race that once left a streamed run's tiles behind after Ctrl-C (the
//! handler's `remove_dir_all` failed with "directory not empty" when the worker created a
//! spill file between its listing and its final `rmdir`).

#[test]
fn a_folder_being_written_into_is_removed_whole() {
    for round in 0..200 {
        let parent = tempfile::tempdir().unwrap();
        let folder = parent.path().join(format!(".spill-{round}"));
        std::fs::create_dir(&folder).unwrap();
        let guard = pss_io::PendingTemporary::register(&folder);
        let writer = {
            let folder = folder.clone();
            std::thread::spawn(move || {
                // Create files until the folder is gone; count them.
                let mut made = 0usize;
                while std::fs::write(folder.join(format!("f{made}")), b"x").is_ok() {
                    made += 1;
                }
                made
            })
        };
        // Let the writer fill the folder a while, then remove it under its feet.
        while std::fs::read_dir(&folder).map_or(0, |d| d.count()) < 200 {
            std::thread::yield_now();
        }
        assert_eq!(pss_io::remove_pending_temporaries(), 1, "round {round}");
        let made = writer.join().unwrap();
        assert!(made >= 200);
        let left: Vec<_> = std::fs::read_dir(parent.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert!(left.is_empty(), "round {round}: left {left:?}");
        drop(guard);
    }
}
