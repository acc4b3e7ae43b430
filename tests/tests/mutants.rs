//! The committed mutation record cannot drift from its lists: MUTANTS.md is what the renderer
//! writes from the committed outcome lists and judgments.

use acc_tests::{
    mutants::{self, Outcomes},
    repo_file,
};

#[test]
fn the_committed_mutation_table_is_what_its_lists_give() {
    let record = repo_file("docs/results/mutants");
    let outcomes = Outcomes::read(&record).expect("the committed outcome lists");
    let equivalent = mutants::read_equivalent(&record.join("equivalent.txt")).expect("equivalent.txt");
    let md = mutants::render(&outcomes, &equivalent).expect("every judgment names a survivor");
    let committed = std::fs::read_to_string(record.join("MUTANTS.md")).expect("MUTANTS.md");
    assert!(
        md == committed,
        "docs/results/mutants/MUTANTS.md is stale: run `cargo run -p acc-tests --example mutation_table`"
    );
}
