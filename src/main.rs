//! The `trmeta` command line: a thin shell over the library.
fn main() {
    println!("trmeta {}", env!("CARGO_PKG_VERSION"));
}
