use clap::Parser;
use std::process::ExitCode;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // FLATCRYPT_SIMD picks the kernel class; a bad value is an error here.
    if let Err(e) = flatcrypt::math::simd_class::init_from_env() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    match flatcrypt::cli::run(flatcrypt::cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
