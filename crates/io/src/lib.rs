//! pss-io: point clouds and meshes in and out of files.
//!
//! | format | read | write | module |
//! |---|---|---|---|
//! | PLY, ascii and binary of both byte orders, any vertex properties | yes | yes | [`ply`] |
//! | OFF, COFF, NOFF, CNOFF | yes | yes | `off` |
//! | OBJ (geometry) | yes | yes | `obj` |
//! | XYZ (`x y z` or `x y z nx ny nz`) | yes | yes | `xyz` |
//! | PCD v0.7, ascii, binary, binary_compressed | yes | yes | [`pcd`] |
//! | LAS, LAZ | yes | no | `las` |
//! | Stanford scan set (`.conf`) | yes | no | [`scanset`] |
//!
//! Everything reads into a [`Model`]: a [`PointCloud`] (positions, normals, colours,
//! confidence, named scalars) and [`Polygons`] (empty for point sets), together with a
//! [`FileInfo`] that says what the file held and what was dropped or skipped.
//!
//! No reader panics or allocates without bound on a malformed file: every allocation is
//! bounded by the bytes actually present, and every error says where it is (line for text,
//! byte offset for binary). A point with a NaN or infinite value is dropped and counted in
//! [`FileInfo::dropped_non_finite`] when the file has no faces; with faces it is an error,
//! since dropping it would renumber the vertices the faces refer to.
//!
//! Writers write to a temporary file beside the target and rename it into place, so a
//! failed write never leaves a half-written file over a good one; [`lost_in`] says what a
//! format would leave out of a model, and [`exit_removing_temporaries`] removes the
//! temporary files of writes cut short by a signal.
//!
//! ```no_run
//! use std::path::Path;
//! let loaded = pss_io::read::<f32>(Path::new("bunny.ply"))?;
//! println!("{} points, {} faces", loaded.model.points.len(), loaded.model.faces.len());
//! pss_io::write(Path::new("bunny.pcd"), &loaded.model, &pss_io::WriteOptions::default())?;
//! # Ok::<(), pss_io::IoError>(())
//! ```

#![warn(missing_docs)]

use std::borrow::Cow;
use std::io::{BufWriter, Write};
use std::path::Path;

use pss_core::Real;
pub use pss_core::{PointCloud, Polygons};

mod binary;
mod builder;
mod error;
mod format;
mod las;
mod model;
mod obj;
mod off;
pub mod pcd;
pub mod ply;
mod progress;
pub mod scanset;
pub mod stream;
mod text;
mod xyz;

pub use error::{IoError, Location};
pub use format::{Format, detect_format};
pub use model::{FileInfo, Loaded, Model};
pub use pcd::PcdEncoding;
pub use ply::PlyEncoding;

use progress::Progress;

/// Bytes of a file's start that [`detect_format`] looks at.
const HEAD: usize = 512;

/// Reads the model in the file at `path`, in the format its content or extension says
/// ([`detect_format`]).
pub fn read<S: Real>(path: &Path) -> Result<Loaded<S>, IoError> {
    read_with_progress(path, &mut |_, _| {})
}

/// [`read`], calling `progress(bytes done, bytes in all)` about every 1% as it decodes
/// (for a scan set, over the `.conf` and all its scans), and once at the end.
pub fn read_with_progress<S: Real>(
    path: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Loaded<S>, IoError> {
    let bytes = read_bounded(path)?;
    let format = detect_format(path, &bytes[..bytes.len().min(HEAD)])?;
    if format == Format::ScanSet {
        return scanset::read(path, &bytes, progress);
    }
    let total = bytes.len() as u64;
    let mut progress = Progress::new(progress, total);
    let loaded = parse(bytes.into(), format, &mut progress).map_err(|e| e.with_path(path))?;
    progress.finish();
    Ok(loaded)
}

/// The most bytes read from a file that is not a regular file (a pipe, a device such as
/// `/dev/zero`), whose size cannot be known beforehand.
pub const MAX_STREAM_BYTES: u64 = 1 << 30;

/// The bytes of the file at `path`. A regular file is read whole; anything else is read
/// only while its first bytes look like a format pss-io reads, and up to
/// [`MAX_STREAM_BYTES`], so that a device without end is an error rather than a read
/// until memory runs out.
fn read_bounded(path: &Path) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| IoError::io(path, e))?;
    if meta.is_file() {
        return std::fs::read(path).map_err(|e| IoError::io(path, e));
    }
    let file = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let mut bytes = Vec::new();
    let mut reader = file.take(MAX_STREAM_BYTES + 1);
    (&mut reader)
        .take(HEAD as u64)
        .read_to_end(&mut bytes)
        .map_err(|e| IoError::io(path, e))?;
    // Unknown content fails here, before the rest is read.
    detect_format(path, &bytes)?;
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| IoError::io(path, e))?;
    if bytes.len() as u64 > MAX_STREAM_BYTES {
        return Err(IoError::unsupported(format!(
            "not a regular file, and longer than the {} MiB read from such files",
            MAX_STREAM_BYTES >> 20
        ))
        .with_path(path));
    }
    Ok(bytes)
}

/// Reads a model of `format` from bytes in memory. A [`Format::ScanSet`] refers to other
/// files and needs a path: it is an error here.
pub fn read_bytes<S: Real>(bytes: &[u8], format: Format) -> Result<Loaded<S>, IoError> {
    if format == Format::ScanSet {
        return Err(IoError::unsupported(
            "a scan set refers to other files: read it from its path",
        ));
    }
    let mut none = |_, _| {};
    parse(
        bytes.into(),
        format,
        &mut Progress::new(&mut none, bytes.len() as u64),
    )
}

/// Decodes a file's bytes of any format but a scan set.
fn parse<S: Real>(
    bytes: Cow<'_, [u8]>,
    format: Format,
    progress: &mut Progress,
) -> Result<Loaded<S>, IoError> {
    match format {
        Format::Ply => ply::read(&bytes, progress),
        Format::Off => off::read(&bytes, progress),
        Format::Obj => obj::read(&bytes, progress),
        Format::Xyz => xyz::read(&bytes, progress),
        Format::Pcd => pcd::read(&bytes, progress),
        // The las crate wants an owned, 'static reader.
        Format::Las => las::read(bytes.into_owned(), progress),
        Format::ScanSet => Err(IoError::unsupported(
            "a scan set refers to other files: read it from its path",
        )),
    }
}

/// Choices for the writers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// The encoding of PLY files (default: binary little-endian).
    pub ply_encoding: PlyEncoding,
    /// The encoding of PCD files (default: binary).
    pub pcd_encoding: PcdEncoding,
}

/// Writes `model` to `path`, in the format its extension names.
///
/// The model is checked first ([`Model::validate`]); the data goes to a temporary file in
/// the same folder, which is renamed over `path` only once complete, so a failed write
/// leaves any old file at `path` as it was (and [`exit_removing_temporaries`] removes the
/// temporary file of a write cut short by a signal). Attributes the format cannot hold are
/// left out: faces in XYZ and PCD; confidence and scalars in OFF, OBJ and XYZ; colours in
/// XYZ. [`lost_in`] lists them, for a caller that would rather refuse.
pub fn write<S: Real>(
    path: &Path,
    model: &Model<S>,
    options: &WriteOptions,
) -> Result<(), IoError> {
    let format = Format::from_path(path).ok_or_else(|| {
        IoError::unsupported("cannot tell the format to write from the file's extension")
            .with_path(path)
    })?;
    check_writable(format).map_err(|e| e.with_path(path))?;
    model.validate().map_err(|e| e.with_path(path))?;
    write_atomically(path, |file| {
        write_to(file, format, model, options).map_err(|e| e.with_path(path))
    })
}

/// Checks, before any work is done, that [`write`] can write a model to `path`: that its
/// extension names a format pss-io writes, that its folder exists, that `path` is not a
/// folder, and that a file can be created in the folder (by creating the temporary file a
/// write would, and removing it). Returns the format. Nothing at `path` is touched.
pub fn check_target(path: &Path) -> Result<Format, IoError> {
    let format = Format::from_path(path).ok_or_else(|| {
        IoError::unsupported(
            "cannot tell the format to write from the file's extension (ply, off, obj, xyz or pcd)",
        )
        .with_path(path)
    })?;
    check_writable(format).map_err(|e| e.with_path(path))?;
    check_folder(path)?;
    Ok(format)
}

/// The part of [`check_target`] that does not look at the extension: `path` is not a
/// folder, its folder exists, and a file can be created there (for files of other kinds,
/// such as `.ppss`, written by [`write_file_atomically`]).
pub fn check_folder(path: &Path) -> Result<(), IoError> {
    if path.is_dir() {
        return Err(IoError::unsupported("is a folder, not a file").with_path(path));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(
            IoError::unsupported(format!("the folder {} does not exist", dir.display()))
                .with_path(path),
        );
    }
    let probe = tempfile::Builder::new()
        .prefix(".pss-io-")
        .tempfile_in(dir)
        .map_err(|e| IoError::io(path, e))?;
    let _pending = PendingTemporary::register(probe.path());
    probe.close().map_err(|e| IoError::io(path, e))?;
    Ok(())
}

/// Writes `bytes` (a report, say) to `path` the way [`write`] writes models: into a
/// temporary file beside `path`, renamed over it only once complete.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomically(path, |file| {
        file.write_all(bytes).map_err(|e| IoError::io(path, e))
    })
}

/// Runs `fill` on a temporary file in `path`'s folder, then syncs it and renames it over
/// `path`. When `fill` fails, the temporary file is removed and `path` is left as it was.
fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> Result<(), IoError>,
) -> Result<(), IoError> {
    let mut out = TempOutput::create(path)?;
    fill(out.file())?;
    out.commit()
}

/// A temporary file in a target's folder, registered for [`remove_pending_temporaries`]:
/// renamed over the target by [`TempOutput::commit`], removed if dropped before.
pub(crate) struct TempOutput {
    tmp: tempfile::NamedTempFile,
    target: std::path::PathBuf,
    _pending: PendingTemporary,
}

impl TempOutput {
    pub(crate) fn create(path: &Path) -> Result<Self, IoError> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut builder = tempfile::Builder::new();
        builder.prefix(".pss-io-");
        if let Some(p) = new_file_permissions(path) {
            builder.permissions(p);
        }
        let tmp = builder.tempfile_in(dir).map_err(|e| IoError::io(path, e))?;
        let pending = PendingTemporary::register(tmp.path());
        Ok(TempOutput {
            tmp,
            target: path.to_path_buf(),
            _pending: pending,
        })
    }

    pub(crate) fn file(&mut self) -> &mut std::fs::File {
        self.tmp.as_file_mut()
    }

    /// Syncs the file and renames it over the target.
    pub(crate) fn commit(self) -> Result<(), IoError> {
        let path = &self.target;
        self.tmp
            .as_file()
            .sync_all()
            .map_err(|e| IoError::io(path, e))?;
        self.tmp
            .persist(path)
            .map_err(|e| IoError::io(path, e.error))?;
        Ok(())
    }
}

/// The temporary files (and folders) in use, for [`remove_pending_temporaries`].
static PENDING: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A temporary file or folder's entry for [`remove_pending_temporaries`], removed from the
/// list when dropped (the file itself is then renamed into place, or removed by its owner).
/// pss-io's writers register their temporary files; a program registers its own temporary
/// folders (the spill files of a streamed run) so that a signal removes them too.
pub struct PendingTemporary(std::path::PathBuf);

impl PendingTemporary {
    /// Registers `path` until the returned guard is dropped.
    pub fn register(path: &Path) -> Self {
        let path = path.to_path_buf();
        PENDING
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(path.clone());
        PendingTemporary(path)
    }
}

impl Drop for PendingTemporary {
    fn drop(&mut self) {
        let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = pending.iter().position(|p| *p == self.0) {
            pending.swap_remove(i);
        }
    }
}

/// Removes the temporary files of the writes in progress (the hidden `.pss-io-XXXXXX`
/// beside each target) and the folders registered as [`PendingTemporary`], and returns how
/// many it removed. The targets are left as they were. A program that exits on a signal
/// wants [`exit_removing_temporaries`] instead.
pub fn remove_pending_temporaries() -> usize {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    remove_all(&mut pending)
}

/// Removes the temporaries as [`remove_pending_temporaries`] does and exits the process
/// with `code`, for a program that is about to exit on a signal (SIGINT, SIGTERM), which
/// skips the destructors that would remove them. The list stays locked until the exit, so
/// another thread that is still working cannot finish first and exit with its own status
/// (its next temporary's guard waits on the lock). Call it from the signal's handler
/// thread (such as `signal-hook`'s iterator), not from a signal handler proper, since it
/// takes a lock.
pub fn exit_removing_temporaries(code: i32) -> ! {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    remove_all(&mut pending);
    std::process::exit(code)
}

fn remove_all(pending: &mut Vec<std::path::PathBuf>) -> usize {
    let mut removed = 0;
    for path in pending.drain(..) {
        let gone = if path.is_dir() {
            remove_folder_in_use(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if gone.is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Removes a folder that the program may still be writing into. The folder is first
/// renamed (beside itself, with a `.removing` suffix), so that files created later under
/// its old name fail instead of landing in it while it is emptied (that race made
/// `remove_dir_all` fail with "directory not empty"); files already open are unlinked
/// with the rest, and a creation already under way when the name changed is caught by
/// trying again.
fn remove_folder_in_use(path: &Path) -> std::io::Result<()> {
    let mut moved = path.as_os_str().to_os_string();
    moved.push(".removing");
    let moved = std::path::PathBuf::from(moved);
    let target = match std::fs::rename(path, &moved) {
        Ok(()) => moved.as_path(),
        Err(_) => path,
    };
    // A creation that looked the old name up before the rename may still land in the
    // folder while it is emptied; no later one can, so a few more tries see it empty.
    let mut result = std::fs::remove_dir_all(target);
    // Up to 0.2 s, for a creating thread that was descheduled under load.
    for _ in 0..100 {
        if result.is_ok() || !target.exists() {
            return Ok(());
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
        result = std::fs::remove_dir_all(target);
    }
    result
}

/// What writing `model` as `format` would leave out, one entry per kind of data with its
/// count (`"12946 faces"`, `"the scalar k1"`): empty when the format holds everything.
/// PLY holds all of a [`Model`]; PCD all but faces; OFF and OBJ positions, normals,
/// colours and faces, not confidence or scalars; XYZ positions and normals only.
pub fn lost_in<S: Real>(format: Format, model: &Model<S>) -> Vec<String> {
    let cloud = &model.points;
    let (faces, colours, confidence, scalars) = match format {
        Format::Ply => (true, true, true, true),
        Format::Pcd => (false, true, true, true),
        Format::Off | Format::Obj => (true, true, false, false),
        Format::Xyz => (false, false, false, false),
        // Not written at all: `write` refuses them.
        Format::Las | Format::ScanSet => (true, true, true, true),
    };
    let mut lost = Vec::new();
    if !faces && !model.faces.is_empty() {
        lost.push(format!("{} faces", model.faces.len()));
    }
    if !colours && cloud.colors().is_some() {
        lost.push("the colours".to_string());
    }
    if !confidence && cloud.confidence().is_some() {
        lost.push("the confidence".to_string());
    }
    if !scalars {
        for s in cloud.scalars() {
            lost.push(format!("the scalar {}", s.name));
        }
    }
    lost
}

/// The permissions for a file written over `path`: those of the file already there, or
/// else (on Unix) the usual `rw-r--r--`, since a temporary file alone would be `rw-------`.
fn new_file_permissions(path: &Path) -> Option<std::fs::Permissions> {
    if let Ok(meta) = std::fs::metadata(path) {
        return Some(meta.permissions());
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        Some(std::fs::Permissions::from_mode(0o644))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

fn check_writable(format: Format) -> Result<(), IoError> {
    if format.is_writable() {
        Ok(())
    } else {
        Err(IoError::unsupported(format!(
            "pss-io cannot write {format} files"
        )))
    }
}

/// Writes `model` in `format` to `w` (buffered internally), after checking it
/// ([`Model::validate`]).
pub fn write_to<S: Real, W: Write>(
    w: W,
    format: Format,
    model: &Model<S>,
    options: &WriteOptions,
) -> Result<(), IoError> {
    check_writable(format)?;
    model.validate()?;
    let mut w = BufWriter::with_capacity(1 << 16, w);
    match format {
        Format::Ply => ply::write(&mut w, model, options.ply_encoding)?,
        Format::Off => off::write(&mut w, model)?,
        Format::Obj => obj::write(&mut w, model)?,
        Format::Xyz => xyz::write(&mut w, model)?,
        Format::Pcd => pcd::write(&mut w, model, options.pcd_encoding)?,
        Format::Las | Format::ScanSet => unreachable!("checked by check_writable"),
    }
    w.flush()?;
    Ok(())
}
