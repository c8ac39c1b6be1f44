//! Fuzzing without cargo-fuzz (which needs nightly): random bytes and mutated valid files
//! (byte flips, truncations, insertions, header counts changed) for every reader. Each must
//! return `Ok` or `Err`: never panic, never allocate absurdly. A counting allocator checks
//! the largest single allocation of each case.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use proptest::prelude::*;
use pss_io::{Format, read_bytes};

/// Records the largest allocation of each thread since its last reset.
struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn record(size: usize) {
    // `try_with`: the thread's slot may be gone while the thread shuts down.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// No allocation may exceed this for inputs of a few hundred bytes.
const LIMIT: usize = 16 << 20;

/// A tiny LAS (format 2: with colour) or LAZ file, written with the las crate.
fn las_bytes(compressed: bool) -> Vec<u8> {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(2).unwrap();
    builder.point_format.is_compressed = compressed;
    let header = builder.into_header().unwrap();
    let mut w = las::Writer::new(std::io::Cursor::new(Vec::new()), header).unwrap();
    {
        for i in 0..5 {
            let p = las::Point {
                x: i as f64,
                y: 2.0 * i as f64,
                z: 0.5,
                intensity: 100 + i as u16,
                color: Some(las::Color::new(256 * i as u16, 0, 65535)),
                ..Default::default()
            };
            w.write_point(p).unwrap();
        }
    }
    w.into_inner().unwrap().into_inner()
}

/// The seed corpus: every file of `tests/corpus`, plus a LAS and a LAZ.
fn corpus() -> Vec<(Format, Vec<u8>)> {
    let mut files: Vec<(Format, Vec<u8>)> = std::fs::read_dir(common::corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| (Format::from_path(&p).unwrap(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort_by(|a, b| a.1.cmp(&b.1));
    files.push((Format::Las, las_bytes(false)));
    files.push((Format::Las, las_bytes(true)));
    files
}

#[test]
fn corpus_files_are_valid() {
    for (format, bytes) in corpus() {
        let l = read_bytes::<f64>(&bytes, format).unwrap_or_else(|e| panic!("{format}: {e}"));
        assert!(l.model.points.len() >= 2, "{format}");
    }
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    /// Replace the n-th run of digits with a large or odd number.
    Number(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Mutation::Flip(i, x)),
        2 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Mutation::Insert(i, b)),
        3 => (0usize..40, prop::sample::select(vec![
            "4294967295", "4294967296", "18446744073709551615", "99999999999999999999",
            "1000000", "0", "-1", "255", "65535", "1e9", "7",
        ])).prop_map(|(n, s)| Mutation::Number(n, s)),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(i, x) => {
            if !bytes.is_empty() {
                bytes[i % len] ^= x;
            }
        }
        Mutation::Truncate(i) => bytes.truncate(i % len),
        Mutation::Insert(i, b) => {
            let at = i % (bytes.len() + 1);
            bytes.splice(at..at, b.iter().copied());
        }
        Mutation::Number(n, s) => {
            let mut runs = Vec::new();
            let mut i = 0;
            while i < bytes.len() {
                if bytes[i].is_ascii_digit() {
                    let start = i;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                    runs.push(start..i);
                } else {
                    i += 1;
                }
            }
            if !runs.is_empty() {
                let r = runs[n % runs.len()].clone();
                bytes.splice(r, s.bytes());
            }
        }
    }
}

fn check(bytes: &[u8], format: Format) -> Result<(), TestCaseError> {
    LARGEST.with(|l| l.set(0));
    let t = std::time::Instant::now();
    let a = read_bytes::<f32>(bytes, format).map(|l| l.model.points.len());
    let b = read_bytes::<f64>(bytes, format).map(|l| l.model.points.len());
    // Both precisions agree on success, except where a value overflows f32.
    if let (Ok(a), Ok(b)) = (&a, &b) {
        prop_assert!(a <= b);
    }
    prop_assert!(
        t.elapsed().as_secs() < 2,
        "{format}: {:?} for {} bytes",
        t.elapsed(),
        bytes.len()
    );
    let largest = LARGEST.with(Cell::get);
    prop_assert!(
        largest <= LIMIT,
        "an allocation of {largest} bytes for {} input bytes",
        bytes.len()
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_never_panic(
        pick in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let files = corpus_cached();
        let (format, original) = &files[pick.index(files.len())];
        let mut bytes = original.clone();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check(&bytes, *format)?;
    }

    #[test]
    fn random_bytes_never_panic(
        format in prop::sample::select(vec![Format::Ply, Format::Off, Format::Obj, Format::Xyz, Format::Pcd, Format::Las]),
        prefix in prop::sample::select(vec![&b""[..], b"ply\nformat ascii 1.0\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n", b"OFF\n", b"LASF", b"# .PCD v0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA binary_compressed\n"]),
        body in prop::collection::vec(any::<u8>(), 0..400),
    ) {
        let mut bytes = prefix.to_vec();
        bytes.extend_from_slice(&body);
        check(&bytes, format)?;
    }
}

fn corpus_cached() -> &'static [(Format, Vec<u8>)] {
    static CORPUS: std::sync::OnceLock<Vec<(Format, Vec<u8>)>> = std::sync::OnceLock::new();
    CORPUS.get_or_init(corpus)
}
