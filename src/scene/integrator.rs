//! Which integrator renders a scene, with its parameters (Mitsuba's `<integrator>` plugins, and the
//! report's `phong`).

/// An integrator and its parameters, as a scene file or the command line chooses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegratorDesc {
    /// The report's Whitted/Phong ray tracer; its depth and light samples are [`crate::Settings::max_depth`]
    /// and [`crate::Settings::light_samples`].
    Phong,
    /// `path`: unidirectional path tracing with next-event estimation and MIS.
    Path {
        /// Longest path, in vertices after the camera (−1: unbounded; 1: only emitters seen directly).
        max_depth: i32,
        /// Depth from which Russian roulette may end paths (default 5).
        rr_depth: u32,
        /// Do not show emitters seen directly by the camera.
        hide_emitters: bool,
    },
    /// `volpath` (and `volpathmis`): `path` through participating media, as Mitsuba's volumetric path tracer;
    /// the same as `path` in a scene without media.
    VolPath {
        /// Longest path, in scattering events (surfaces and media) after the camera (−1: unbounded).
        max_depth: i32,
        /// Depth from which Russian roulette may end paths (default 5).
        rr_depth: u32,
        /// Do not show emitters seen directly by the camera.
        hide_emitters: bool,
    },
    /// `ptracer`: particle tracing, paths from the lights joined to the camera at every surface.
    ParticleTracer {
        /// Longest path, in vertices as for `path` (−1: unbounded; 1: only emitters seen directly).
        max_depth: i32,
        /// Depth after which Russian roulette may end paths (default 5).
        rr_depth: u32,
        /// Do not show emitters seen directly by the camera.
        hide_emitters: bool,
    },
    /// `direct`: direct illumination only, by emitter and BSDF sampling combined with MIS.
    Direct {
        /// Emitter samples per shading point (default 1).
        emitter_samples: u32,
        /// BSDF samples per shading point (default 1).
        bsdf_samples: u32,
        /// Do not show emitters seen directly by the camera.
        hide_emitters: bool,
    },
    /// `depth`: distance to the first hit along each camera ray (0 for a miss).
    Depth,
    /// Shading normals at the first hit, as colours `(n + 1) / 2` (black for a miss).
    Normals,
    /// One output variable of the first hit as the image (Mitsuba's `aov` integrator without an inner
    /// integrator; its values raw, up to three channels).
    Aov(AovKind),
}

/// A quantity of the first surface a camera ray meets, as Mitsuba's `aov` integrator names them (zero where
/// the ray meets nothing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AovKind {
    /// The material's diffuse reflectance (Mitsuba's `eval_diffuse_reflectance`).
    Albedo,
    /// Distance along the camera ray.
    Depth,
    /// World-space position.
    Position,
    /// Texture coordinates.
    Uv,
    /// Geometric normal.
    GeoNormal,
    /// Shading normal.
    ShNormal,
    /// Derivative of the position along u.
    DpDu,
    /// Derivative of the position along v.
    DpDv,
    /// Index of the primitive within its shape (a mesh's face; 0 for a sphere).
    PrimIndex,
}

impl AovKind {
    /// Every kind, in Mitsuba's order.
    pub const ALL: [AovKind; 9] = [
        AovKind::Albedo,
        AovKind::Depth,
        AovKind::Position,
        AovKind::Uv,
        AovKind::GeoNormal,
        AovKind::ShNormal,
        AovKind::DpDu,
        AovKind::DpDv,
        AovKind::PrimIndex,
    ];

    /// Mitsuba's name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            AovKind::Albedo => "albedo",
            AovKind::Depth => "depth",
            AovKind::Position => "position",
            AovKind::Uv => "uv",
            AovKind::GeoNormal => "geo_normal",
            AovKind::ShNormal => "sh_normal",
            AovKind::DpDu => "dp_du",
            AovKind::DpDv => "dp_dv",
            AovKind::PrimIndex => "prim_index",
        }
    }

    /// The kind of Mitsuba's name, or `None` (`duv_dx`, `duv_dy` and `shape_index` are not supported).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The suffixes of its channels, as Mitsuba names them after the AOV's name and a dot.
    pub fn channels(&self) -> &'static [&'static str] {
        match self {
            AovKind::Albedo => &["R", "G", "B"],
            AovKind::Depth => &["T"],
            AovKind::Uv => &["U", "V"],
            AovKind::PrimIndex => &["I"],
            AovKind::Position | AovKind::GeoNormal | AovKind::ShNormal | AovKind::DpDu | AovKind::DpDv => {
                &["X", "Y", "Z"]
            }
        }
    }
}

/// An output variable a scene asks for beside its image: its name and kind (Mitsuba's `aovs` entry
/// `name:kind`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AovChannel {
    /// The name its channels start with.
    pub name: String,
    /// What it holds.
    pub kind: AovKind,
}

impl IntegratorDesc {
    /// The registry name.
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorDesc::Phong => "phong",
            IntegratorDesc::Path { .. } => "path",
            IntegratorDesc::VolPath { .. } => "volpath",
            IntegratorDesc::ParticleTracer { .. } => "ptracer",
            IntegratorDesc::Direct { .. } => "direct",
            IntegratorDesc::Depth => "depth",
            IntegratorDesc::Normals => "normals",
            IntegratorDesc::Aov(_) => "aov",
        }
    }

    /// True for the integrators that compute radiance in Mitsuba's physical units.
    pub fn is_physically_based(&self) -> bool {
        matches!(
            self,
            IntegratorDesc::Path { .. }
                | IntegratorDesc::VolPath { .. }
                | IntegratorDesc::ParticleTracer { .. }
                | IntegratorDesc::Direct { .. }
        )
    }

    /// Mitsuba's `path` with its defaults.
    pub const DEFAULT_PATH: IntegratorDesc = IntegratorDesc::Path { max_depth: -1, rr_depth: 5, hide_emitters: false };

    /// Mitsuba's `direct` with its defaults.
    pub const DEFAULT_DIRECT: IntegratorDesc =
        IntegratorDesc::Direct { emitter_samples: 1, bsdf_samples: 1, hide_emitters: false };
}

/// A registered integrator: name, summary and parameters (for `raylab integrators`).
pub struct IntegratorInfo {
    /// Name for `--integrator` and `<integrator type=...>`.
    pub name: &'static str,
    /// One line.
    pub summary: &'static str,
    /// Parameters as (name, default, help).
    pub params: &'static [(&'static str, &'static str, &'static str)],
}

/// The integrators, in the order `raylab integrators` lists them.
pub const INTEGRATORS: &[IntegratorInfo] = &[
    IntegratorInfo {
        name: "phong",
        summary: "the report's Whitted ray tracer with Phong shading (default for built-in scenes)",
        params: &[
            ("max_depth", "5", "recursion depth: 1 = camera rays only, each mirror or glass bounce adds one"),
            ("light_samples", "16", "shadow rays per spherical area light (soft shadows)"),
        ],
    },
    IntegratorInfo {
        name: "path",
        summary: "path tracing with next-event estimation, MIS (power heuristic) and Russian roulette (Mitsuba's)",
        params: &[
            ("max_depth", "-1", "longest path in vertices (-1 unbounded, 1 only emitters seen directly)"),
            ("rr_depth", "5", "depth from which Russian roulette may end a path"),
            ("hide_emitters", "false", "hide emitters seen directly from the camera"),
        ],
    },
    IntegratorInfo {
        name: "volpath",
        summary: "path tracing through participating media (Mitsuba's volpath; path without media)",
        params: &[
            ("max_depth", "-1", "longest path in scattering events, surfaces and media (-1 unbounded)"),
            ("rr_depth", "5", "depth from which Russian roulette may end a path"),
            ("hide_emitters", "false", "hide emitters seen directly from the camera"),
        ],
    },
    IntegratorInfo {
        name: "ptracer",
        summary: "particle tracing: paths from the lights joined to the camera at every surface (Mitsuba's ptracer)",
        params: &[
            ("max_depth", "-1", "longest path in vertices as for path (-1 unbounded, 1 only emitters seen directly)"),
            ("rr_depth", "5", "depth after which Russian roulette may end a path"),
            ("hide_emitters", "false", "hide emitters seen directly from the camera"),
        ],
    },
    IntegratorInfo {
        name: "direct",
        summary: "direct illumination by emitter and BSDF sampling with MIS (Mitsuba's)",
        params: &[
            ("emitter_samples", "1", "emitter samples per shading point"),
            ("bsdf_samples", "1", "BSDF samples per shading point"),
            ("hide_emitters", "false", "hide emitters seen directly from the camera"),
        ],
    },
    IntegratorInfo { name: "depth", summary: "distance to the first hit (an AOV, for debugging)", params: &[] },
    IntegratorInfo {
        name: "normals",
        summary: "shading normal at the first hit as (n + 1) / 2 (an AOV, for debugging)",
        params: &[],
    },
];
