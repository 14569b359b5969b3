// One control interval of the twin in compiled code: bicast_advance moves the two tip magnets
// (mocap bodies) along a straight line at every physics step, switches the robot's friction between
// static and kinetic (Karnopp), and refines the steps where walls or fast motion need it, calling
// mj_step once per (sub)step. It is exactly the loop of bicast_sim.physics.twin.Twin._advance_python
// (the reference the tests hold it to, bit for bit): same operations, same order, no fused
// multiply-adds (built with -ffp-contract=off). Built into the magnet plugin's library
// (bicast_sim.physics.plugin) and called through ctypes (bicast_sim.physics.stepper).
//
// Units are the model's: mm, s, rad; speeds mm/s.

#include <math.h>
#include <stdlib.h>

#include <mujoco/mujoco.h>

// Everything the loop reads besides the model and the data; fixed for one Twin (field order and
// types mirror bicast_sim.physics.stepper.StepperConfig).
typedef struct {
  int mocap[2];            // mocap ids of the two tips
  int friction_geoms[2];   // the robot's collision geoms whose sliding friction switches
  int dof_first;           // first dof of the robot
  int ndof;                // 4 (planar: x, y, z, yaw) or 6 (free: x, y, z and three rotations)
  int z_qpos;              // qpos address of the robot's height
  int wall_counter;        // sensordata address of the robot-wall contact counter
  int stick_slip;          // 1 when kinetic µ < static µ (else the friction never switches)
  int wall_substeps;       // substeps per step while the robot touches a side wall
  int fast_substeps;       // substeps per step while it moves fast or is off the lid
  double mu_static, mu_kinetic;
  double stick_speed;      // the robot sticks while its fastest point is slower (mm/s)
  double half_length;      // robot half-length (mm): spin × half-length is its ends' speed
  double fast_speed;       // refine above this speed (mm/s)
  double off_lid_z;        // refine below this height (mm)
  double base_dt;          // the model's physics step (s)
} BicastStepper;

// Speed of the robot's fastest point from a dof velocity: |linear| + |angular| × half-length
// (the linear part over x, y only, or x, y, z).
static double point_speed(const double* v, int ndof, int linear_dims, double half_length) {
  double lin = v[0] * v[0] + v[1] * v[1];
  if (linear_dims == 3) lin += v[2] * v[2];
  double ang = 0.0;
  for (int i = 3; i < ndof; i++) ang += v[i] * v[i];
  return sqrt(lin) + sqrt(ang) * half_length;
}

static void update_friction(mjModel* m, const mjData* d, const BicastStepper* s) {
  double speed = point_speed(d->qvel + s->dof_first, s->ndof, 2, s->half_length);
  double mu = speed > s->stick_speed ? s->mu_kinetic : s->mu_static;
  m->geom_friction[3 * s->friction_geoms[0]] = mu;
  m->geom_friction[3 * s->friction_geoms[1]] = mu;
}

static int substeps_needed(const mjData* d, const BicastStepper* s) {
  // The velocity expected at the end of the next step, so that a snap is refined from its start.
  double v[6];
  for (int i = 0; i < s->ndof; i++) {
    v[i] = d->qvel[s->dof_first + i] + d->qacc[s->dof_first + i] * s->base_dt;
  }
  double speed = point_speed(v, s->ndof, 3, s->half_length);
  if (speed > s->fast_speed || d->qpos[s->z_qpos] < s->off_lid_z) return s->fast_substeps;
  return d->sensordata[s->wall_counter] > 0 ? s->wall_substeps : 1;
}

// The tips where their straight path has them after `done` steps: start + done·delta.
static void place_tips(mjData* d, const BicastStepper* s, const double* start, const double* delta,
                       double done) {
  for (int t = 0; t < 2; t++) {
    for (int c = 0; c < 3; c++) {
      d->mocap_pos[3 * s->mocap[t] + c] = start[3 * t + c] + done * delta[3 * t + c];
    }
  }
}

// Steps first … first + k − 1, each as `sub` mj_steps of the current timestep, the tips placed
// before each step where they are at its end (after j + 1 steps); they stay there for its substeps.
static void steps(mjModel* m, mjData* d, const BicastStepper* s, const double* start,
                  const double* delta, int first, int k, int sub) {
  for (int j = first; j < first + k; j++) {
    place_tips(d, s, start, delta, (double)(j + 1));
    for (int i = 0; i < sub; i++) mj_step(m, d);
  }
}

// n physics steps: the tips move every step along their straight path (held through a refined
// step's substeps) and end at start + n·delta. Friction and refinement are decided once per chunk of `chunk` steps (the last
// may be shorter). solref0 is scratch for ngeom numbers. Returns the number of mj_step calls made.
int bicast_advance(mjModel* m, mjData* d, const BicastStepper* s, const double* start,
                   const double* delta, int n, int chunk, double* solref0) {
  int calls = 0;
  for (int first = 0; first < n; first += chunk) {
    int k = n - first < chunk ? n - first : chunk;
    if (s->stick_slip) update_friction(m, d, s);
    int sub = substeps_needed(d, s);
    if (sub > 1) {
      double dt = m->opt.timestep;
      for (int g = 0; g < m->ngeom; g++) solref0[g] = m->geom_solref[mjNREF * g];
      m->opt.timestep = dt / sub;
      for (int g = 0; g < m->ngeom; g++) m->geom_solref[mjNREF * g] = solref0[g] / sub;
      steps(m, d, s, start, delta, first, k, sub);
      m->opt.timestep = dt;
      for (int g = 0; g < m->ngeom; g++) m->geom_solref[mjNREF * g] = solref0[g];
      calls += k * sub;
    } else {
      steps(m, d, s, start, delta, first, k, 1);
      calls += k;
    }
  }
  place_tips(d, s, start, delta, (double)n);
  return calls;
}
