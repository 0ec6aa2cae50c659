//! BSDFs described by their Mitsuba parameters, and built the way a material layer would: the per-material
//! tables once, then a `Bsdf` per hit borrowing them.

use raylab::bsdf::{
    Bsdf, Conductor, Dielectric, Diffuse, MicrofacetType, Plastic, PlasticParams, RoughConductor, RoughDielectric,
    RoughPlastic, RoughPlasticParams, ThinDielectric, conductor_ior,
};
use raylab::geometry::Vec3;

/// A BSDF by its Mitsuba parameters (colours as RGB triples, indices as `int_ior`/`ext_ior`).
#[derive(Clone, Copy, Debug)]
pub enum Spec {
    /// `diffuse`.
    Diffuse { reflectance: [f32; 3] },
    /// `conductor` with a named `material`.
    Conductor { material: &'static str, spec: [f32; 3] },
    /// `conductor` with `eta` and `k`.
    ConductorEtaK { eta: [f32; 3], k: [f32; 3] },
    /// `roughconductor` with a named `material`.
    RoughConductor {
        dist: MicrofacetType,
        alpha_u: f32,
        alpha_v: f32,
        sample_visible: bool,
        material: &'static str,
        spec: [f32; 3],
    },
    /// `dielectric`.
    Dielectric { int_ior: f32, ext_ior: f32, spec_r: [f32; 3], spec_t: [f32; 3] },
    /// `thindielectric`.
    ThinDielectric { int_ior: f32, ext_ior: f32, spec_r: [f32; 3], spec_t: [f32; 3] },
    /// `roughdielectric`.
    RoughDielectric {
        dist: MicrofacetType,
        alpha_u: f32,
        alpha_v: f32,
        sample_visible: bool,
        int_ior: f32,
        ext_ior: f32,
        spec_r: [f32; 3],
        spec_t: [f32; 3],
    },
    /// `plastic`.
    Plastic { int_ior: f32, ext_ior: f32, diffuse: [f32; 3], spec: [f32; 3], nonlinear: bool },
    /// `roughplastic`.
    RoughPlastic {
        dist: MicrofacetType,
        alpha: f32,
        int_ior: f32,
        ext_ior: f32,
        diffuse: [f32; 3],
        spec: [f32; 3],
        nonlinear: bool,
        sample_visible: bool,
    },
}

/// What a material keeps for its BSDFs.
pub enum Tables {
    None,
    Plastic(PlasticParams),
    RoughPlastic(Box<RoughPlasticParams>),
}

/// Mitsuba's `Texture::mean` of a constant RGB texture: the mean of its channels.
fn mean(c: [f32; 3]) -> f32 {
    (c[0] + c[1] + c[2]) / 3.0
}

fn ior(material: &str) -> (Vec3, Vec3) {
    conductor_ior(material).unwrap_or_else(|| panic!("unknown conductor {material}"))
}

impl Spec {
    /// The material-level precomputation.
    pub fn tables(&self) -> Tables {
        match *self {
            Spec::Plastic { int_ior, ext_ior, diffuse, spec, nonlinear } => Tables::Plastic(
                PlasticParams::new(int_ior / ext_ior, nonlinear).with_texture_means(mean(diffuse), mean(spec)),
            ),
            Spec::RoughPlastic { dist, alpha, int_ior, ext_ior, diffuse, spec, nonlinear, sample_visible } => {
                Tables::RoughPlastic(Box::new(
                    RoughPlasticParams::new(dist, alpha, int_ior / ext_ior, sample_visible, nonlinear)
                        .with_texture_means(mean(diffuse), mean(spec)),
                ))
            }
            _ => Tables::None,
        }
    }

    /// The BSDF at a hit, borrowing `tables` (made by [`Spec::tables`]).
    pub fn bsdf<'a>(&self, tables: &'a Tables) -> Bsdf<'a> {
        let v = Vec3::from_array;
        match (*self, tables) {
            (Spec::Diffuse { reflectance }, _) => Bsdf::Diffuse(Diffuse { reflectance: v(reflectance) }),
            (Spec::Conductor { material, spec }, _) => {
                let (eta, k) = ior(material);
                Bsdf::Conductor(Conductor { eta, k, specular_reflectance: v(spec) })
            }
            (Spec::ConductorEtaK { eta, k }, _) => {
                Bsdf::Conductor(Conductor { eta: v(eta), k: v(k), specular_reflectance: Vec3::ONE })
            }
            (Spec::RoughConductor { dist, alpha_u, alpha_v, sample_visible, material, spec }, _) => {
                let (eta, k) = ior(material);
                Bsdf::RoughConductor(RoughConductor {
                    distribution: dist,
                    alpha_u,
                    alpha_v,
                    sample_visible,
                    eta,
                    k,
                    specular_reflectance: v(spec),
                })
            }
            (Spec::Dielectric { int_ior, ext_ior, spec_r, spec_t }, _) => Bsdf::Dielectric(Dielectric {
                eta: int_ior / ext_ior,
                specular_reflectance: v(spec_r),
                specular_transmittance: v(spec_t),
            }),
            (Spec::ThinDielectric { int_ior, ext_ior, spec_r, spec_t }, _) => Bsdf::ThinDielectric(ThinDielectric {
                eta: int_ior / ext_ior,
                specular_reflectance: v(spec_r),
                specular_transmittance: v(spec_t),
            }),
            (Spec::RoughDielectric { dist, alpha_u, alpha_v, sample_visible, int_ior, ext_ior, spec_r, spec_t }, _) => {
                Bsdf::RoughDielectric(RoughDielectric {
                    distribution: dist,
                    alpha_u,
                    alpha_v,
                    sample_visible,
                    eta: int_ior / ext_ior,
                    specular_reflectance: v(spec_r),
                    specular_transmittance: v(spec_t),
                })
            }
            (Spec::Plastic { diffuse, spec, .. }, Tables::Plastic(p)) => {
                Bsdf::Plastic(Plastic::new(p, v(diffuse), v(spec)))
            }
            (Spec::RoughPlastic { diffuse, spec, .. }, Tables::RoughPlastic(p)) => {
                Bsdf::RoughPlastic(RoughPlastic::new(p, v(diffuse), v(spec)))
            }
            (s, _) => panic!("tables do not belong to {s:?}"),
        }
    }

    /// Whether the BSDF scatters from both sides.
    pub fn two_sided(&self) -> bool {
        matches!(self, Spec::Dielectric { .. } | Spec::ThinDielectric { .. } | Spec::RoughDielectric { .. })
    }
}
