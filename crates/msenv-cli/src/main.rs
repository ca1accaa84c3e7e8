//! `msenv`: multi-scale environment maps for glossy surfaces of varying roughness.

mod bake;
mod bench;
mod bench_ibl;
mod common;
mod compare;
mod demo;
mod demo_ggx;
mod info;
mod lut;
mod opts;
mod probe;
mod project;
mod reference;
mod render;
mod scene_env;
mod seq;
mod video_seq;
mod view;
mod web;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "msenv", version, about = "Multi-scale environment maps: prefilter captured HDR light with the Phong lobe \
at every roughness, store it as a 3-D volume or a cube mip chain, and check it against the exact reference.")]
struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Prefilter an environment into a multi-scale map (KTX2).
    Bake(bake::Args),
    /// Bake every frame of a sequence (pattern, glob or directory), resumably, optionally one shard.
    BakeSeq(seq::BakeSeqArgs),
    /// Make a dynamic test sequence from a still panorama: rotation, a moving light, exposure drift.
    SynthSeq(seq::SynthSeqArgs),
    /// The real-time viewer: orbit, environment, material, layout and quality controls; sequences.
    View(view::Args),
    /// A static browser viewer of a scene (three.js, WebGL2): writes it to a folder, --serve serves it.
    Web(web::Args),
    /// The split-sum DFG table (GGX scale and bias, Charlie sheen) as KTX2 or 16-bit PNG.
    Lut(lut::Args),
    /// Evaluate a map (or the exact reference) for given directions and shininess.
    Probe(probe::Args),
    /// Draw an environment as an angular map, mirror ball, fisheye or dual-fisheye image.
    Project(project::Args),
    /// Describe an environment image or a KTX2 map.
    Info(info::Args),
    /// Time the bake and measure its error against the exact reference.
    Bench(bench::Args),
    /// Render a scene with the fast path (GPU, or CPU fallback).
    Render(render::Args),
    /// Render a scene by brute force over every environment texel.
    Reference(reference::Args),
    /// Compare two images: 8-bit differences, PSNR, FLIP, a heat map.
    Compare(compare::Args),
    /// The paper's experiments end to end on the embedded default; writes DIR/index.html.
    Demo(demo::Args),
}

/// glibc's malloc raises its mmap threshold each time a mapped block is
/// freed (up to 32 MiB); the bake's buffers of a few MiB then come from the
/// heap and stay resident after they are freed, so a 1024×512 GGX cube bake
/// peaked at 68 MiB resident with 41 MiB of live heap (valgrind massif). A
/// fixed threshold keeps blocks of 1 MiB and more mapped and gives them back
/// when freed: 55–57 MiB, and 49 MiB with the GGX chain's source copy freed
/// before its filtered levels (`IblChain::bake`; docs/PERFORMANCE.md, "Peak
/// memory"). Only for the one-shot `bake`, whose pages are new either way:
/// where a process bakes again and again (`bench`, `bake-seq`, the viewer)
/// every block would be mapped and faulted anew, and `bench`'s cube chain
/// took 20–30 % longer.
fn fixed_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter (glibc takes its
    // arenas' locks to do so).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

fn main() {
    // `msenv info … | head` must end quietly, as Unix tools do, not panic on EPIPE.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        let _ = rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global();
    }
    let result = match cli.cmd {
        Cmd::Bake(a) => {
            fixed_mmap_threshold();
            bake::run(a)
        }
        Cmd::BakeSeq(a) => seq::run_bake_seq(a),
        Cmd::SynthSeq(a) => seq::run_synth_seq(a),
        Cmd::View(a) => view::run(a),
        Cmd::Web(a) => web::run(a),
        Cmd::Lut(a) => lut::run(a),
        Cmd::Probe(a) => probe::run(a),
        Cmd::Project(a) => project::run(a),
        Cmd::Info(a) => info::run(a),
        Cmd::Bench(a) => bench::run(a),
        Cmd::Render(a) => render::run(a),
        Cmd::Reference(a) => reference::run(a),
        Cmd::Compare(a) => compare::run(a),
        Cmd::Demo(a) => demo::run(a),
    };
    if let Err(e) = result {
        eprintln!("msenv: error: {e:#}");
        std::process::exit(1);
    }
}
