# Status of the QP controller after one control cycle.
# header.stamp is the stamp of the joint state the cycle answered.
std_msgs/Header header

# QP solver status code of this cycle (see QP_* below) and a human-readable text.
uint8 QP_SOLVED = 0
uint8 QP_MAX_ITER = 1
uint8 QP_PRIMAL_INFEASIBLE = 2
uint8 QP_DUAL_INFEASIBLE = 3
uint8 QP_NOT_RUN = 4
uint8 QP_ERROR = 5
uint8 QP_RELAXED = 6     # the hard QP had no solution: constraints relaxed by priority
uint8 qp_status
string qp_status_text

# Solver iterations this cycle.
uint32 iterations

# Time spent in each phase of this cycle [us]: state estimation, QP assembly (model,
# tasks, constraints), QP solve, and the whole step.
float64 estimate_time_us
float64 build_time_us
float64 solve_time_us
float64 total_time_us

# Cumulative counts since start: failed QP solves (the last command was held), control
# deadlines missed (state arrived before the previous cycle finished, or too late), cycles run.
uint64 qp_failures
uint64 missed_deadlines
uint64 cycle_count

# What the controller did this cycle.
uint8 MODE_RUNNING = 0   # a command computed by the QP (possibly clamped by the guard)
uint8 MODE_HOLD = 1      # the last valid command held (QP failure, bad input, waiting for data)
uint8 MODE_RESYNC = 2    # the reference re-synchronised to the measured state this cycle
uint8 MODE_FAULT = 3     # a fault was declared this cycle (e.g. a run of encoder outliers)
uint8 MODE_RELAXED = 4   # a command computed by the relaxed QP: some constraint rows did not hold
uint8 mode

# Cumulative counts since start (per kind on /diagnostics): inputs rejected (messages, set-points,
# bounds, parameters), encoder samples replaced by the gate's prediction, faults declared,
# cycles whose command the guard clamped, re-initialisations (the clock went back), cycles run
# with an IMU sample older than their joint state.
uint64 rejected_inputs
uint64 measurement_outliers
uint64 measurement_faults
uint64 guard_activations
uint64 resets
uint64 imu_stale

# The relaxation (when the hard QP has no solution, constraints are relaxed by priority, see
# controller_pkg.qp.lexicographic_relaxation): rows relaxed this cycle, their names
# ("<constraint>/<row>", at most 16), the largest relaxation this cycle [row units: m/s^2,
# rad/s^2 or rad/s], and cumulative counts: cycles relaxed, hard QPs that failed, cycles whose
# solver time budget ran out (the last command was held).
uint32 relaxed_rows
string[] relaxed_row_names
float64 max_relaxation
uint64 relaxed_cycles
uint64 hard_qp_failures
uint64 budget_exhausted

# Cumulative count of distance queries (collision pairs) answered only by the engine's fallback
# query with looser tolerances (a coal failure retried; see controller_pkg.collision).
uint64 distance_fallbacks
