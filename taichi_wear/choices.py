"""Every choice list of the program, declared once: the spec schema (``Literal[...]``), the
library's checks and the command line's options (enums) are all built from these."""

WEAR_MODELS = ("improved", "classic", "integral")  # wear.laws.WEAR_LAWS: paper Eq. 17 / peak pressure / int p v dt
STAGE_UPDATES = ("relax", "ab2", "euler")         # coupled.loop.stage_rate, relaxed_stage_rate: wear across a stage
PRECISIONS = ("f64", "f32")                       # floating-point type of the dynamics kernel
ARCHES = ("cpu", "cuda", "vulkan")                # Taichi backends (backend.init)
SAMPLING = ("random", "lhs", "sobol", "saltelli")  # campaign.design.unit_samples
RELIEF_SHAPES = ("linear", "parabolic")           # deviation.relief_deviation_m: exponent 1 or 2
DUTY_BASES = ("time", "cycles")                   # coupled.duty.DutyTable: what the bins' fractions are of
LUBRICANT_TYPES = ("mineral", "pao", "ester", "polyglycol")  # gearset.Lubricant.oil_type; alpha derived for mineral only
PRESSURE_VISCOSITY_CORRELATED = ("mineral",)  # wear.lubrication.GOLD_2001: the oils whose alpha may be derived
