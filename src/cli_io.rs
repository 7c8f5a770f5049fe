//! Printing for the command line that never panics: a closed pipe (`bikecheck | head`) must not
//! abort a run before its recording is finished, so write errors on stdout are ignored.

/// Write `text` to stdout, ignoring errors (e.g. a reader that went away).
pub fn out(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(text.as_bytes());
    let _ = stdout.flush();
}

/// `print!` that ignores a closed stdout.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli_io::out(&format!($($arg)*)) };
}

/// `println!` that ignores a closed stdout.
#[macro_export]
macro_rules! outln {
    () => { $crate::cli_io::out("\n") };
    ($($arg:tt)*) => { $crate::cli_io::out(&(format!($($arg)*) + "\n")) };
}

/// `-` as an output path: standard output.
pub fn is_stdout(path: &std::path::Path) -> bool {
    path.as_os_str() == "-"
}

/// One output a command was asked to write, as given on the command line.
#[derive(Debug, Clone, Copy)]
pub struct Output<'a> {
    /// The flag that named it (`--json`, `--csv`, `--rrd`, `--plot` ...).
    pub flag: &'a str,
    /// The path (`-` = stdout).
    pub path: &'a std::path::Path,
    /// Whether this output may go to stdout (`-`); binary outputs (PNG, Rerun) may not.
    pub stdout_ok: bool,
    /// The file name extension it must have (`png`), if any.
    pub extension: Option<&'a str>,
}

impl<'a> Output<'a> {
    /// A text/data output that may go to stdout.
    pub fn data(flag: &'a str, path: &'a std::path::Path) -> Self {
        Self {
            flag,
            path,
            stdout_ok: true,
            extension: None,
        }
    }

    /// A binary file output (never stdout), with a required extension if given.
    pub fn file(flag: &'a str, path: &'a std::path::Path, extension: Option<&'a str>) -> Self {
        Self {
            flag,
            path,
            stdout_ok: false,
            extension,
        }
    }
}

/// `path` made absolute without needing it to exist (its folder is resolved when it exists),
/// for telling whether two paths name the same file.
fn resolved(path: &std::path::Path) -> std::path::PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    match (std::fs::canonicalize(dir), path.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => path.to_owned(),
    }
}

/// Check a command's outputs before any work is done, so that a long run is never lost to a
/// bad path: at most one output on stdout (`-`), and only where the output allows it; no
/// output that is a directory, has the wrong extension, cannot be created, or names the same
/// file as an input (`inputs`: what it is, path) or as another output. Every error names the
/// flag and the path and says what is allowed.
pub fn check_outputs(
    outputs: &[Output],
    inputs: &[(&str, &std::path::Path)],
) -> anyhow::Result<()> {
    let to_stdout: Vec<&Output> = outputs.iter().filter(|o| is_stdout(o.path)).collect();
    if let Some(o) = to_stdout.iter().find(|o| !o.stdout_ok) {
        anyhow::bail!(
            "{} -: this output is a binary file and cannot go to stdout; give a file name",
            o.flag
        );
    }
    if to_stdout.len() > 1 {
        let flags: Vec<String> = to_stdout.iter().map(|o| format!("{} -", o.flag)).collect();
        anyhow::bail!(
            "{}: only one output can go to stdout (`-`); give the others a file name",
            flags.join(" and ")
        );
    }
    let files: Vec<&Output> = outputs.iter().filter(|o| !is_stdout(o.path)).collect();
    for (i, o) in files.iter().enumerate() {
        let shown = o.path.display();
        if o.path.is_dir() {
            anyhow::bail!(
                "{} {shown}: is a directory; a file name is expected (a new file, or one to replace)",
                o.flag
            );
        }
        if let Some(ext) = o.extension {
            let ok = o
                .path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case(ext));
            if !ok {
                anyhow::bail!("{} {shown}: expected a file name ending in .{ext}", o.flag);
            }
        }
        let here = resolved(o.path);
        for (what, p) in inputs {
            if resolved(p) == here {
                anyhow::bail!(
                    "{} {shown}: is the {what}; writing there would overwrite it, give another file name",
                    o.flag
                );
            }
        }
        if let Some(other) = files[..i].iter().find(|x| resolved(x.path) == here) {
            anyhow::bail!(
                "{} {} and {} {shown}: the same file; give each output its own file name",
                other.flag,
                other.path.display(),
                o.flag,
            );
        }
        crate::report::check_writable(o.path)
            .map_err(|e| anyhow::anyhow!("{} {shown}: cannot write there ({e})", o.flag))?;
    }
    Ok(())
}
