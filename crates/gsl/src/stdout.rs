//! Printing that fails instead of panicking: `println!` panics when stdout is full or closed
//! (`gsl run --print-config > /dev/full`); `outln!` returns the error, and `main` turns it into
//! a short message and a non-zero exit.

/// `println!` returning `Result<(), gsl::Error>`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err($crate::Error::Stdout)
    }};
}

/// `print!` returning `Result<(), gsl::Error>` (and flushing, as the text is usually last).
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut o = std::io::stdout().lock();
        write!(o, $($arg)*).and_then(|_| o.flush()).map_err($crate::Error::Stdout)
    }};
}
