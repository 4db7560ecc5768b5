fn main() {
    std::process::exit(cogent::cli::main());
}
