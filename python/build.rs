//! Lets a binary linked against libpython find it at run time (maturin's
//! extension build does not link libpython at all).

fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
