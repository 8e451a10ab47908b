fn main() {
    // Puts `src/syntax/grammar.lalrpop` at `OUT_DIR/syntax/grammar.rs`.
    lalrpop::Configuration::new()
        .use_cargo_dir_conventions()
        .emit_rerun_directives(true)
        .process()
        .expect("the grammar compiles");
}
