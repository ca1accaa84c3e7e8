//! The SH9 irradiance of an environment as the file `msenv bake --sh`
//! writes (and the Python package's `bake(sh=True)`): the nine coefficients
//! in EXT_lights_image_based's order and normalisation
//! (`msenv_core::microfacet::sh` states both), and E at the six axes.

use msenv_core::env::Environment;
use msenv_core::microfacet::sh::{Sh9Irradiance, Sh9Radiance};
use std::path::{Path, PathBuf};

/// The irradiance E(n) = Σ c_i Y_i(n) of an environment.
pub fn irradiance(env: &Environment) -> Sh9Irradiance {
    Sh9Radiance::project(env).irradiance()
}

/// `NAME.sh.json` beside the maps: the output name without `.ktx2`.
pub fn output_path(base: &Path) -> PathBuf {
    let mut s = if base.extension().is_some_and(|e| e == "ktx2") { base.with_extension("") } else { base.to_path_buf() }.into_os_string();
    s.push(".sh.json");
    PathBuf::from(s)
}

/// The JSON text of the file.
pub fn json(env: &Environment, source: &str) -> String {
    let e = irradiance(env);
    let axes: serde_json::Map<String, serde_json::Value> = [("+X", msenv_core::DVec3::X), ("-X", msenv_core::DVec3::NEG_X), ("+Y", msenv_core::DVec3::Y), ("-Y", msenv_core::DVec3::NEG_Y), ("+Z", msenv_core::DVec3::Z), ("-Z", msenv_core::DVec3::NEG_Z)]
        .into_iter()
        .map(|(k, d)| (k.to_string(), serde_json::json!(e.eval(d))))
        .collect();
    let v = serde_json::json!({
        "msenv": env!("CARGO_PKG_VERSION"),
        "source": source,
        "irradianceCoefficients": e.to_ext_lights_image_based(),
        "convention": "EXT_lights_image_based irradianceCoefficients: irradiance E(n) = sum_i c_i Y_i(n), real orthonormal SH with the Condon-Shortley phase, order (0,0) (1,-1) (1,0) (1,1) (2,-2) (2,-1) (2,0) (2,1) (2,2), directions in msenv's world frame (+Y up); Lambertian radiance is kd * E / pi",
        "irradiance_at_axes": axes,
    });
    serde_json::to_string_pretty(&v).expect("JSON of numbers and strings")
}
