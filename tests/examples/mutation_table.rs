//! Writes docs/results/mutants/MUTANTS.md, the mutation-score table of RELIABILITY.md, from the
//! outcome lists committed beside it; given a cargo-mutants output directory, first copies that
//! run's lists there (sorted, so the record does not depend on the order the jobs finished).
//!
//! `cargo run -p acc-tests --example mutation_table [-- mutants.out]`

use std::{error::Error, fs, path::PathBuf};

use acc_tests::mutants::{self, LISTS, Outcomes};

fn main() -> Result<(), Box<dyn Error>> {
    let record = acc_tests::repo_file("docs/results/mutants");
    if let Some(run) = std::env::args_os().nth(1).map(PathBuf::from) {
        let outcomes = Outcomes::read(&run)?;
        for (name, list) in LISTS.iter().zip(outcomes.lists()) {
            let text: String = list.iter().map(|m| format!("{m}\n")).collect();
            write_atomically(&record.join(name), &text)?;
        }
    }
    let outcomes = Outcomes::read(&record)?;
    let equivalent = mutants::read_equivalent(&record.join("equivalent.txt"))?;
    let md = mutants::render(&outcomes, &equivalent)?;
    write_atomically(&record.join("MUTANTS.md"), &md)?;
    println!("wrote {}", record.join("MUTANTS.md").display());
    Ok(())
}

/// Writes beside the target, then renames: no half-written record.
fn write_atomically(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, text)?;
    fs::rename(&tmp, path)
}
