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
