//! The `rotbatch` command-line tool.

fn main() {
    eprintln!("rotbatch: the command-line tool is not built yet");
    std::process::exit(2);
}
