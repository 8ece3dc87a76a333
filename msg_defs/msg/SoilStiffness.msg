# One soil-stiffness estimate per analysed excitation cycle (or window). SI units.
# Angles in rad. Non-computable numbers are NaN (never a made-up value); see status/reason.

# status bits
uint32 STATUS_OK = 0
uint32 STATUS_NOT_STEADY = 1        # excitation frequency or amplitude changing within the interval
uint32 STATUS_JUMP_MODE = 2         # drum bounces (subharmonic Omega/2, contact lost for > 1 cycle)
uint32 STATUS_GAP = 4               # lost samples (first_index jump) or timestamp gap/jump in the interval
uint32 STATUS_SATURATED = 8         # accelerometer at its range limit
uint32 STATUS_BAD_SAMPLES = 16      # NaN/inf samples in the interval
uint32 STATUS_NO_FRAME = 32         # frame channel missing: frame inertia not in the contact force
uint32 STATUS_LOW_AMPLITUDE = 64    # vibration too small to analyse (excitation off or very low)
uint32 STATUS_FIT_POOR = 128        # regression residual too large
uint32 STATUS_CONTACT_LOSS = 256    # information: the drum lost contact in this cycle
uint32 STATUS_SOIL_MASS_IDENTIFIED = 512  # information: soil mass identified from loss of contact

std_msgs/Header header          # stamp: end of the analysed interval
uint64 cycle_index              # running count of analysed cycles (windows) in this stream
float64 duration                # s, length of the analysed interval
uint64 first_sample_index       # sample index of the first sample analysed
uint64 sample_count             # samples analysed

float64 ks                      # N/m, published soil stiffness (see method)
float64 cs                      # N*s/m, published soil damping
float64 ks_uncertainty          # N/m, one standard deviation of ks
float64 frequency               # Hz, mean excitation frequency over the interval
float64 eccentric_moment        # kg*m, m0e0 in force
bool valid                      # ks/cs usable
uint32 status                   # STATUS_* bits
string method                   # method behind ks/cs: "regression", "harmonic" or "model_fit"
string reason                   # human-readable reason when not valid (empty when valid)
float64 quality                 # 0..1, fit quality (1 = perfect)

# every method's result (NaN when not computed)
float64 ks_regression           # N/m, Fc-zd/zd_dot loop regression over the contact part
float64 cs_regression           # N*s/m
float64 ks_harmonic             # N/m, Anderegg & Kaufmann harmonic method with soil-mass/frame corrections
float64 cs_harmonic             # N*s/m
float64 ks_model_fit            # N/m, inverse fit of the 3DOF model over a window
float64 cs_model_fit            # N*s/m
float64 soil_mass               # kg, apparent soil mass used
bool soil_mass_identified       # soil mass identified from the data (else: configured prior)

# drum response and contact
float64 phase_lag               # rad, lag of the drum's lowest point behind the eccentric's lowest point
float64 drum_amplitude          # m, half of the drum's peak-to-peak displacement
float64 contact_loss_fraction   # 0..1, fraction of the cycle with contact force <= 0
float64 contact_force_max       # N, compression positive
float64 contact_force_min       # N

# roller intelligent-compaction measurement values (ICMVs)
float64 cmv                     # 300 * A(2 Omega) / A(Omega) (Geodynamik CMV)
float64 rmv                     # A(Omega/2) / A(Omega) (resonant meter value, jump indicator)
float64 ccv                     # Sakai CCV, 100 * sum(A(0.5,1.5,2,2.5,3 Omega)) / (A(0.5 Omega) + A(Omega))
float64 e_modulus               # Pa, Evib-like modulus from the loading branch via Lundberg

# pooling (see roller_twin.estimation.pooling)
uint32 pooled_cycles            # intervals whose loop regressions make up ks/cs (this one and the
                                # latest consistent valid ones before it); 1: this interval only,
                                # 0: no ks; ks_regression/cs_regression are always this interval's

# secant stiffness (see roller_twin.estimation.modulus); ks above is a tangent stiffness
float64 ks_secant               # N/m, secant P / z at the drum's lowest point: the soil spring force
                                # over the total soil deflection from the unloaded surface, on the
                                # Lundberg law fitted for e_modulus (NaN where e_modulus is NaN). Plate
                                # load tests relate load to total settlement: compare them with this.
                                # ks is the loop regression's slope about the operating point (a
                                # tangent, dynamic stiffness): equal for a linear soil, ks > ks_secant
                                # on a hardening (Lundberg) soil
