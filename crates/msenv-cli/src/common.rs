//! What the subcommands share: loading inputs, defaults, progress bars.

use anyhow::{Context, Result, bail};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use msenv_core::filter::Quality;
use msenv_core::layout::RadiusKind;
use msenv_core::pixel::Format;
use msenv_io::load::{LoadOptions, Loaded, Projection};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LayoutArg {
    Volume,
    Cube,
    Both,
}

impl LayoutArg {
    pub fn layouts(self) -> msenv::Layouts {
        match self {
            LayoutArg::Volume => msenv::Layouts::Volume,
            LayoutArg::Cube => msenv::Layouts::Cube,
            LayoutArg::Both => msenv::Layouts::Both,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum QualityArg {
    Draft,
    Default,
    High,
}

impl QualityArg {
    pub fn quality(self) -> Quality {
        match self {
            QualityArg::Draft => Quality::Draft,
            QualityArg::Default => Quality::Default,
            QualityArg::High => Quality::High,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    Rgba16f,
    Rgba32f,
    Rgb9e5,
    B10g11r11,
}

impl FormatArg {
    pub fn format(self) -> Format {
        match self {
            FormatArg::Rgba16f => Format::Rgba16f,
            FormatArg::Rgba32f => Format::Rgba32f,
            FormatArg::Rgb9e5 => Format::Rgb9e5,
            FormatArg::B10g11r11 => Format::B10g11r11,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ProjectionArg {
    Latlong,
    Hcross,
    Vcross,
    Faces,
    /// Debevec light-probe angular map: disk radius linear in the angle from the centre, r = θ/π.
    Angular,
    /// A chrome ball photographed from afar: its centre shows what is behind the camera.
    Mirrorball,
    /// One equidistant lens, r = f·θ (see --fov).
    Fisheye,
    /// A 360° camera's unstitched frame: two lenses back to back, left half front.
    DualFisheye,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EvalArg {
    /// The measured best per layout: rows for the cube, harmonics for the volume (the GPU bake: texel).
    Auto,
    /// Directly at every texel and voxel centre.
    Texel,
    /// Tabulated row kernels on the pyramid's lat-long grid, then resampled.
    Rows,
    /// At the vertices of geodesic domes (finer for sharper lobes), interpolated.
    Domes,
    /// Spherical harmonics (Phong, CPU): the exact reference's sum, the lobe's series cut at 1e-7 of its peak (broad lobes: 1.5e-5 at s = 2), on a lat-long grid per shininess, then resampled.
    Harmonics,
}

impl EvalArg {
    /// The evaluation asked for (`None`: the measured default per layout).
    pub fn evaluation(self) -> Option<msenv_core::filter::Evaluation> {
        match self {
            EvalArg::Auto => None,
            EvalArg::Texel => Some(msenv_core::filter::Evaluation::TexelCentres),
            EvalArg::Rows => Some(msenv_core::filter::Evaluation::RowKernels),
            EvalArg::Domes => Some(msenv_core::filter::Evaluation::Domes),
            EvalArg::Harmonics => Some(msenv_core::filter::Evaluation::Harmonics),
        }
    }

    /// (cube, volume) evaluations.
    pub fn evaluations(self) -> (msenv_core::filter::Evaluation, msenv_core::filter::Evaluation) {
        msenv::plan::evaluations(self.evaluation())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RadiusArg {
    Sqrt,
    Log,
}

impl RadiusArg {
    pub fn kind(self) -> RadiusKind {
        match self {
            RadiusArg::Sqrt => RadiusKind::Sqrt,
            RadiusArg::Log => RadiusKind::Log,
        }
    }
}

/// How to read environment inputs.
#[derive(clap::Args, Clone, Debug)]
pub struct InputArgs {
    /// Layout of the input; detected from its shape when omitted (2:1 lat-long,
    /// 4:3 horizontal cross, 3:4 vertical cross, six files = faces, a square
    /// with black corners = angular, with a warning).
    #[arg(long, value_enum)]
    pub projection: Option<ProjectionArg>,
    /// Refuse inputs whose header claims more pixels than this (checked before decoding).
    #[arg(long, default_value_t = msenv_io::load::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
    #[command(flatten)]
    pub lens: LensArgs,
}

/// The lens of a disk projection (angular, mirrorball, fisheye, dual-fisheye).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct LensArgs {
    /// Field of view in degrees: a fisheye lens's (default 180); each lens of a
    /// dual fisheye (default 190; `F,B` for front, back); the part of a mirror
    /// ball kept about its centre (default 320: the rim, which reflects the
    /// 20° around the view direction, is cut).
    #[arg(long, value_name = "DEG[,DEG]", allow_hyphen_values = true)]
    pub fov: Option<String>,
    /// Centre of the lens circle in pixels from the image's top-left corner
    /// (default the image's centre; dual: `X1,Y1,X2,Y2`, default the halves' centres).
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub lens_center: Option<String>,
    /// Radius of the lens circle (the ball's, the disk's) in pixels (default
    /// half the shorter side, of each half for dual; dual: `R` or `R1,R2`).
    #[arg(long, value_name = "PX[,PX]", allow_hyphen_values = true)]
    pub lens_radius: Option<String>,
    /// Where the camera (the front lens, the map's centre) looks: default
    /// 0,0,-1, the lat-long centre; a mirror ball's centre shows the opposite way.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub view_dir: Option<String>,
}

/// Numbers separated by commas; `flag` names them in the error.
fn numbers(flag: &str, s: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{flag} {s:?}: expected numbers separated by commas"))?;
    if v.iter().any(|x| !x.is_finite()) {
        bail!("{flag} {s:?}: numbers must be finite");
    }
    Ok(v)
}

impl LensArgs {
    /// The library's lens parameters (their ranges are checked where the
    /// image size is known, by the loader).
    pub fn params(&self) -> Result<msenv_core::projection::LensParams> {
        let mut p = msenv_core::projection::LensParams::default();
        if let Some(s) = &self.fov {
            p.fov_deg = numbers("--fov", s)?;
        }
        if let Some(s) = &self.lens_center {
            let v = numbers("--lens-center", s)?;
            if v.len() % 2 != 0 {
                bail!("--lens-center {s:?}: expected X,Y pairs (X1,Y1,X2,Y2 for dual-fisheye)");
            }
            p.center = v.chunks(2).map(|c| [c[0], c[1]]).collect();
        }
        if let Some(s) = &self.lens_radius {
            p.radius = numbers("--lens-radius", s)?;
        }
        if let Some(s) = &self.view_dir {
            p.view = Some(parse_vec3(s).map_err(|e| anyhow::anyhow!("--view-dir: {e}"))?);
        }
        Ok(p)
    }

    /// The flags given, as text for fingerprints ("" when none).
    pub fn text(&self) -> String {
        let mut t = String::new();
        for (k, v) in [("fov", &self.fov), ("lens-center", &self.lens_center), ("lens-radius", &self.lens_radius), ("view-dir", &self.view_dir)] {
            if let Some(v) = v {
                t.push_str(&format!(" {k}={v}"));
            }
        }
        t
    }
}

impl ProjectionArg {
    pub fn projection(self) -> Projection {
        use msenv_core::projection::Kind;
        match self {
            ProjectionArg::Latlong => Projection::LatLong,
            ProjectionArg::Hcross => Projection::HCross,
            ProjectionArg::Vcross => Projection::VCross,
            ProjectionArg::Faces => Projection::Faces,
            ProjectionArg::Angular => Projection::Disk(Kind::Angular),
            ProjectionArg::Mirrorball => Projection::Disk(Kind::MirrorBall),
            ProjectionArg::Fisheye => Projection::Disk(Kind::Fisheye),
            ProjectionArg::DualFisheye => Projection::Disk(Kind::DualFisheye),
        }
    }
}

impl InputArgs {
    pub fn options(&self) -> Result<LoadOptions> {
        Ok(LoadOptions { projection: self.projection.map(ProjectionArg::projection), max_pixels: self.max_pixels, lens: self.lens.params()? })
    }
}

/// Loads the given files, or the embedded default when there are none;
/// prints the loader's warnings.
pub fn load(paths: &[PathBuf], input: &InputArgs) -> Result<Loaded> {
    let loaded = msenv::load_environment(paths, &input.options()?)?;
    for w in &loaded.warnings {
        eprintln!("msenv: warning: {w}");
    }
    Ok(loaded)
}

/// A progress bar on a terminal, nothing otherwise.
pub struct Bar(pub ProgressBar);

impl Bar {
    pub fn new(total: u64, what: &str) -> Self {
        let pb = if std::io::stderr().is_terminal() && std::env::var_os("MSENV_NO_PROGRESS").is_none() {
            let pb = ProgressBar::new(total);
            pb.set_style(
                ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
                    .unwrap()
                    .progress_chars("=> "),
            );
            pb.set_message(what.to_string());
            pb
        } else {
            ProgressBar::hidden()
        };
        Bar(pb)
    }
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl msenv_core::progress::Progress for Bar {
    fn inc(&self, n: u64) {
        self.0.inc(n);
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// A bar per piece of work on a terminal (`msenv::Bars`).
pub struct TermBars;
impl msenv::Bars for TermBars {
    fn bar(&self, units: u64, what: &str) -> Box<dyn msenv_core::progress::Progress + '_> {
        Box::new(Bar::new(units, what))
    }
}

/// Refuses to write over any input file.
pub fn check_not_input(out: &Path, inputs: &[PathBuf]) -> Result<()> {
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(o) = canon(out) {
        for i in inputs {
            if canon(i).as_deref() == Some(o.as_path()) {
                bail!("{}: output would overwrite an input file", out.display());
            }
        }
    }
    Ok(())
}

/// Peak resident memory of this process so far (Linux `VmHWM`), in bytes.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub fn parse_vec3(s: &str) -> Result<msenv_core::DVec3> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("direction {s:?}: expected three numbers x,y,z"))?;
    if v.len() != 3 {
        bail!("direction {s:?}: expected three numbers x,y,z");
    }
    let d = msenv_core::DVec3::new(v[0], v[1], v[2]);
    if !(d.length() > 0.0 && d.is_finite()) {
        bail!("direction {s:?}: must be finite and non-zero");
    }
    Ok(d.normalize())
}

pub fn mib(b: u64) -> f64 {
    b as f64 / (1 << 20) as f64
}

/// The median of timings (the upper one of an even count).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
