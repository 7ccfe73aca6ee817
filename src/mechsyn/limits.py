"""Supported ranges of spec values and of CLI options (SI units), in one place.

The spec models (`mechsyn.schema.models`) and the CLI's options both read them; this module imports
nothing, so `mechsyn --help` stays fast. The ranges keep every intermediate of the analyses finite in
double precision (squares of coordinates, k L^2, m l^2...) and are documented in docs/spec.md.
"""

MAX_COORDINATE = 1e9  # |x|, |y| of any point (m)
LENGTH_RANGE = (1e-9, 1e9)  # lengths, free lengths (m)
MASS_RANGE = (1e-12, 1e9)  # kg
MAX_INERTIA = 1e12  # kg m^2
MAX_FORCE = 1e9  # |F_x|, |F_y| of a load (N)
MAX_MOMENT = 1e12  # |M_z| of a load, |tau| of a torque (N m)
MAX_GRAVITY = 1e3  # |g_x|, |g_y| (m/s^2)
STIFFNESS_RANGE = (1e-9, 1e12)  # N/m
MAX_DAMPING = 1e12  # N s/m
MAX_ANGLE = 1e6  # |phi| (rad)
DURATION_RANGE = (1e-6, 1e6)  # s
MAX_RATIO = 1e6  # |gear ratio|, design parameters a1, a2
MAX_LINKAGE = 500  # links and joints of a general linkage (the rank test is dense: cubic in the size)
STARTS_RANGE = (100, 1_000_000)  # Newton starts of the first equilibria round (spec and --starts)
DEFAULT_STARTS = 200  # Newton grid starts of the first round of the equilibria search
MAX_SQP_STARTS = 2000  # --method sqp: SLSQP runs one start at a time, about 2.5 ms each
MAX_SWEEP_DESIGNS = 10_000_000  # designs of one sweep (grid product or --random N)
MAX_SWEEP_BATCH = 100_000  # designs per Dask task
