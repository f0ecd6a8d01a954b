//! Renders the capture a scene file asks for, until the CLI subcommand exists:
//! `cargo run --release -p sslf-sim --example capture -- samples/room/scene.json OUT_DIR`.

use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: capture SCENE.json OUT_DIR");
        std::process::exit(2);
    }
    let progress = |p: sslf_sim::Progress<'_>| match p {
        sslf_sim::Progress::Message(m) => println!("{}", m.trim_end()),
        sslf_sim::Progress::Image { set, done, total } if done == total => {
            println!("  {set}: {total} images")
        }
        _ => {}
    };
    match sslf_sim::capture_scene_file(
        &PathBuf::from(&args[1]),
        &PathBuf::from(&args[2]),
        None,
        &progress,
    ) {
        Ok(s) => println!(
            "wrote {} images and {} sidecars in {:.2} s",
            s.images,
            s.sidecars.len(),
            s.seconds
        ),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
