/* bicast.magnets: a MuJoCo passive engine plugin for the wrench of the tip magnets on the robot.
 *
 * A line-by-line C port of bicast_sim/physics/magnetics.py::wrench_on_magnets (the reference; the
 * tests hold this file to it at rtol 1e-9). The math, in SI units:
 *
 *   - each tip magnet (cylinder, axial) is two end discs of charge +-M*pi*R^2, each integrated with
 *     a 5-point rule: centre weight 1/4, four points at radius R*sqrt(2/3) with weight 3/16;
 *   - each robot magnet is two sub-dipoles of moment m/2 on its axis at +-sqrt(L^2/12 - R^2/4)
 *     (a flat magnet, L^2/12 < R^2/4: four of m/4 on a transverse ring of radius
 *     sqrt(2 (R^2/4 - L^2/12)));
 *   - a charge q gives B = mu0/(4pi) q r/|r|^3, G[i][j] = dB_i/dx_j;
 *   - force on a sub-dipole F_j = m_i G[i][j]; torque m x B plus lever x F about the magnet centre.
 *
 * Each site's z axis is that magnet's magnetisation direction (north side) and its origin the
 * magnet centre. Tip sites normally sit on mocap bodies; magnet sites on the robot body (the
 * robot's magnets act on one another too, but inside one rigid body those forces cancel and are
 * left out, as in the reference).
 *
 * Config attributes (all strings): tip_sites, magnet_sites (space-separated site names),
 * tip_diameter_mm, tip_length_mm, tip_remanence_T, magnet_diameter_mm, magnet_length_mm,
 * magnet_remanence_T, length_unit_m (model length unit in m), force_unit_N (model force unit in N;
 * the torque unit is force_unit_N * length_unit_m).
 *
 * Errors: a missing site or a bad number stops init with mju_error naming it (the Python bindings
 * raise it as an exception); a library built against another MuJoCo version refuses to register,
 * and init warns and returns -1 should it be reached anyway.
 *
 * The parsed configuration lives in plugin_data and is read-only after init, so simulations that
 * share it (mujoco.rollout threads, mujoco.batch) are safe; scratch memory comes from the mjData
 * stack; nstate = 0. MuJoCo skips passive plugins when both the spring and the damper flags are
 * disabled.
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define PLUGIN_NAME "bicast.magnets"

/* Disc quadrature of each tip face and sub-dipoles of each robot magnet (see magnetics.py). */
#define DISC_POINTS 5          /* centre + ring */
#define DISC_RING_POINTS 4
#define DISC_CENTRE_WEIGHT 0.25
#define FLAT_RING_POINTS 4     /* sub-dipoles of a flat magnet */
#define CHARGES_PER_TIP (2 * DISC_POINTS)
#define ERRLEN 512

static const char* const kAttributes[] = {
  "tip_sites",          "magnet_sites",
  "tip_diameter_mm",    "tip_length_mm",    "tip_remanence_T",
  "magnet_diameter_mm", "magnet_length_mm", "magnet_remanence_T",
  "length_unit_m",      "force_unit_N",
};
#define NATTRIBUTE ((int)(sizeof(kAttributes) / sizeof(kAttributes[0])))

/* One instance's configuration, in SI units; written in init, read-only afterwards. */
typedef struct {
  int ntip;
  int nmag;
  int* tip_site;                                /* site ids (ntip) */
  int* mag_site;                                /* site ids (nmag) */
  double tip_radius_m;
  double tip_length_m;
  double tip_face_charge_Am;                    /* M * pi * R^2 */
  double mag_radius_m;
  double mag_length_m;
  int nsub;                                     /* sub-dipoles per robot magnet: 2 or 4 */
  double sub_axial_m;                           /* axial offset of the pair (nsub == 2) */
  double sub_radius_m;                          /* transverse ring radius (nsub == 4) */
  double sub_moment_Am2;                        /* |m| / nsub */
  double k;                                     /* mu0 / (4 pi) */
  double length_unit_m;
  double force_unit_N;
  double disc_cos[DISC_RING_POINTS], disc_sin[DISC_RING_POINTS];
  double sub_cos[FLAT_RING_POINTS], sub_sin[FLAT_RING_POINTS];
} MagnetConfig;


/*------------------------------------- configuration -------------------------------------------*/

static void config_free(MagnetConfig* c) {
  if (c) {
    mju_free(c->tip_site);
    mju_free(c->mag_site);
    mju_free(c);
  }
}


/* Parse a positive, finite number; return 0 on success, -1 (with a message in err) otherwise. */
static int read_positive(const mjModel* m, int instance, const char* key, double* out, char* err) {
  const char* s = mj_getPluginConfig(m, instance, key);
  if (!s || !s[0]) {
    snprintf(err, ERRLEN, PLUGIN_NAME ": config attribute '%s' is missing", key);
    return -1;
  }
  char* end = NULL;
  double v = strtod(s, &end);
  while (end && (*end == ' ' || *end == '\t' || *end == '\n')) {
    end++;
  }
  if (end == s || !end || *end != '\0' || !isfinite(v) || v <= 0) {
    snprintf(err, ERRLEN,
             PLUGIN_NAME ": config attribute '%s' must be a finite number > 0, got '%s'", key, s);
    return -1;
  }
  *out = v;
  return 0;
}


/* Resolve the space-separated site names of `key` into a fresh array; return the count, or -1
 * with a message in err. */
static int read_sites(const mjModel* m, int instance, const char* key, int** ids, char* err) {
  *ids = NULL;
  const char* s = mj_getPluginConfig(m, instance, key);
  if (!s || !s[0]) {
    snprintf(err, ERRLEN,
             PLUGIN_NAME ": config attribute '%s' is missing (space-separated site names)", key);
    return -1;
  }
  size_t len = strlen(s);
  char* buf = (char*)mju_malloc(len + 1);
  int* out = (int*)mju_malloc(sizeof(int) * (len / 2 + 1));  /* at most (len+1)/2 names */
  if (!buf || !out) {
    mju_free(buf);
    mju_free(out);
    snprintf(err, ERRLEN, PLUGIN_NAME ": out of memory");
    return -1;
  }
  memcpy(buf, s, len + 1);
  int n = 0;
  for (char* p = buf; *p;) {
    while (*p == ' ' || *p == '\t' || *p == '\n') {
      *p++ = '\0';
    }
    if (!*p) {
      break;
    }
    char* name = p;
    while (*p && *p != ' ' && *p != '\t' && *p != '\n') {
      p++;
    }
    if (*p) {
      *p++ = '\0';
    }
    int id = mj_name2id(m, mjOBJ_SITE, name);
    if (id < 0) {
      snprintf(err, ERRLEN, PLUGIN_NAME ": site '%s' named in %s is not in the model", name, key);
      mju_free(buf);
      mju_free(out);
      return -1;
    }
    out[n++] = id;
  }
  mju_free(buf);
  if (n == 0) {
    mju_free(out);
    snprintf(err, ERRLEN, PLUGIN_NAME ": config attribute '%s' names no site", key);
    return -1;
  }
  *ids = out;
  return n;
}


/* Parse and check one instance's config; NULL (with a message in err) on failure. */
static MagnetConfig* config_parse(const mjModel* m, int instance, char* err) {
  MagnetConfig* c = (MagnetConfig*)mju_malloc(sizeof(MagnetConfig));
  if (!c) {
    snprintf(err, ERRLEN, PLUGIN_NAME ": out of memory");
    return NULL;
  }
  memset(c, 0, sizeof(MagnetConfig));

  double tip_d_mm, tip_l_mm, tip_br, mag_d_mm, mag_l_mm, mag_br;
  c->ntip = read_sites(m, instance, "tip_sites", &c->tip_site, err);
  c->nmag = c->ntip < 0 ? -1 : read_sites(m, instance, "magnet_sites", &c->mag_site, err);
  if (c->ntip < 0 || c->nmag < 0 ||
      read_positive(m, instance, "tip_diameter_mm", &tip_d_mm, err) ||
      read_positive(m, instance, "tip_length_mm", &tip_l_mm, err) ||
      read_positive(m, instance, "tip_remanence_T", &tip_br, err) ||
      read_positive(m, instance, "magnet_diameter_mm", &mag_d_mm, err) ||
      read_positive(m, instance, "magnet_length_mm", &mag_l_mm, err) ||
      read_positive(m, instance, "magnet_remanence_T", &mag_br, err) ||
      read_positive(m, instance, "length_unit_m", &c->length_unit_m, err) ||
      read_positive(m, instance, "force_unit_N", &c->force_unit_N, err)) {
    config_free(c);
    return NULL;
  }

  /* Same expressions, in the same order, as CylinderMagnet in magnetics.py. */
  const double mu0 = 4e-7 * M_PI;
  c->k = mu0 / (4.0 * M_PI);
  c->tip_radius_m = 0.5e-3 * tip_d_mm;
  c->tip_length_m = 1e-3 * tip_l_mm;
  c->tip_face_charge_Am = (tip_br / mu0) * M_PI * (c->tip_radius_m * c->tip_radius_m);
  c->mag_radius_m = 0.5e-3 * mag_d_mm;
  c->mag_length_m = 1e-3 * mag_l_mm;
  double mag_volume = M_PI * (c->mag_radius_m * c->mag_radius_m) * c->mag_length_m;
  /* magnetics.subdipole_layout: axial minus transverse second moment decides the layout */
  double anisotropy = (c->mag_length_m * c->mag_length_m) / 12.0 - (c->mag_radius_m * c->mag_radius_m) / 4.0;
  if (anisotropy >= 0.0) {
    c->nsub = 2;
    c->sub_axial_m = sqrt(anisotropy);
    c->sub_radius_m = 0.0;
  } else {
    c->nsub = FLAT_RING_POINTS;
    c->sub_axial_m = 0.0;
    c->sub_radius_m = sqrt(-2.0 * anisotropy);
  }
  c->sub_moment_Am2 = ((mag_br / mu0) * mag_volume) / c->nsub;

  for (int k = 0; k < DISC_RING_POINTS; k++) {
    double phi = 2.0 * M_PI * k / DISC_RING_POINTS;
    c->disc_cos[k] = cos(phi);
    c->disc_sin[k] = sin(phi);
  }
  for (int k = 0; k < FLAT_RING_POINTS; k++) {
    double phi = 2.0 * M_PI * k / FLAT_RING_POINTS;
    c->sub_cos[k] = cos(phi);
    c->sub_sin[k] = sin(phi);
  }
  return c;
}


/*------------------------------------- geometry ------------------------------------------------*/

/* Magnetisation axis of a site: the z column of its world rotation, normalised. */
static void site_axis(const mjData* d, int site, double a[3]) {
  const mjtNum* R = d->site_xmat + 9 * site;
  a[0] = R[2];
  a[1] = R[5];
  a[2] = R[8];
  double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  a[0] /= n;
  a[1] /= n;
  a[2] /= n;
}


static void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}


/* Two unit vectors completing the unit axis a to a right-handed frame
 * (magnetics._perpendicular_frame). */
static void perpendicular_frame(const double a[3], double e1[3], double e2[3]) {
  double helper[3] = {0, 0, 0};
  if (fabs(a[0]) < 0.9) {
    helper[0] = 1.0;
  } else {
    helper[1] = 1.0;
  }
  cross(a, helper, e1);
  double n = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  e1[0] /= n;
  e1[1] /= n;
  e1[2] /= n;
  cross(a, e1, e2);
}


/* Quadrature charges of tip t (magnetics.tip_charges): 5 north-face points, then 5 south-face
 * points. */
static void tip_charges(const MagnetConfig* c, const mjData* d, int t, double pos[][3], double* q) {
  int site = c->tip_site[t];
  double centre[3], a[3], e1[3], e2[3];
  for (int i = 0; i < 3; i++) {
    centre[i] = d->site_xpos[3 * site + i] * c->length_unit_m;
  }
  site_axis(d, site, a);
  perpendicular_frame(a, e1, e2);

  double disc[DISC_POINTS][3] = {{0, 0, 0}};
  double weight[DISC_POINTS];
  weight[0] = DISC_CENTRE_WEIGHT;
  double ring_r = sqrt(2.0 / 3.0) * c->tip_radius_m;
  for (int k = 0; k < DISC_RING_POINTS; k++) {
    for (int i = 0; i < 3; i++) {
      disc[k + 1][i] = ring_r * (c->disc_cos[k] * e1[i] + c->disc_sin[k] * e2[i]);
    }
    weight[k + 1] = (1.0 - DISC_CENTRE_WEIGHT) / DISC_RING_POINTS;
  }

  double half = 0.5 * c->tip_length_m;
  for (int p = 0; p < DISC_POINTS; p++) {
    for (int i = 0; i < 3; i++) {
      pos[p][i] = centre[i] + half * a[i] + disc[p][i];
      pos[DISC_POINTS + p][i] = centre[i] - half * a[i] + disc[p][i];
    }
    q[p] = c->tip_face_charge_Am * weight[p];
    q[DISC_POINTS + p] = -q[p];
  }
}


/*------------------------------------- plugin callbacks ----------------------------------------*/

static int magnets_nstate(const mjModel* m, int instance) {
  return 0;
}


static int magnets_init(const mjModel* m, mjData* d, int instance) {
  if (mj_version() != mjVERSION_HEADER) {
    mju_warning(PLUGIN_NAME ": built against MuJoCo %d but running MuJoCo %d; rebuild the plugin",
                mjVERSION_HEADER, mj_version());
    return -1;
  }
  char err[ERRLEN] = "";
  MagnetConfig* c = config_parse(m, instance, err);
  if (!c) {
    /* Everything is freed: raise MuJoCo's error with the reason (Python sees it in the exception);
     * should a user error handler return, fail the usual way. */
    mju_error("%s", err);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)c;
  return 0;
}


static void magnets_destroy(mjData* d, int instance) {
  config_free((MagnetConfig*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}


static void magnets_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  /* no state */
}


/* The wrench on every robot magnet at the current site poses, in model units, at the magnet centre:
 * force[3 j + i], torque[3 j + i] for magnet j. */
static void magnet_wrenches(const MagnetConfig* c, mjData* d, double* force_out, double* torque_out) {
  mj_markStack(d);
  int ncharge = CHARGES_PER_TIP * c->ntip;
  mjtNum* cpos = mj_stackAllocNum(d, 3 * ncharge);
  mjtNum* kq = mj_stackAllocNum(d, ncharge);  /* mu0/(4pi) * charge */
  for (int t = 0; t < c->ntip; t++) {
    tip_charges(c, d, t, (double(*)[3])(cpos + 3 * CHARGES_PER_TIP * t), kq + CHARGES_PER_TIP * t);
  }
  for (int n = 0; n < ncharge; n++) {
    kq[n] *= c->k;
  }

  const double torque_unit = c->force_unit_N * c->length_unit_m;

  for (int j = 0; j < c->nmag; j++) {
    int site = c->mag_site[j];
    double centre[3], a[3], e1[3], e2[3], mom[3];
    for (int i = 0; i < 3; i++) {
      centre[i] = d->site_xpos[3 * site + i] * c->length_unit_m;
    }
    site_axis(d, site, a);
    perpendicular_frame(a, e1, e2);
    for (int i = 0; i < 3; i++) {
      mom[i] = c->sub_moment_Am2 * a[i];
    }

    double force[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
    for (int s = 0; s < c->nsub; s++) {
      /* magnetics.magnet_subdipoles: the axial pair +h, -h, or the transverse ring */
      double lever[3], p[3];
      for (int i = 0; i < 3; i++) {
        if (c->nsub == 2) {
          lever[i] = (s == 0 ? c->sub_axial_m : -c->sub_axial_m) * a[i];
        } else {
          lever[i] = c->sub_radius_m * (c->sub_cos[s] * e1[i] + c->sub_sin[s] * e2[i]);
        }
        p[i] = centre[i] + lever[i];
      }

      /* B and F = G^T m at p, summed over all tip charges */
      double b[3] = {0, 0, 0}, f[3] = {0, 0, 0};
      for (int n = 0; n < ncharge; n++) {
        double r[3] = {p[0] - cpos[3 * n], p[1] - cpos[3 * n + 1], p[2] - cpos[3 * n + 2]};
        double inv_d2 = 1.0 / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        double qk_d3 = kq[n] * inv_d2 * sqrt(inv_d2);  /* mu0/(4pi) q / |r|^3 */
        double rm = r[0] * mom[0] + r[1] * mom[1] + r[2] * mom[2];
        double g_rm = 3.0 * qk_d3 * rm * inv_d2;
        for (int i = 0; i < 3; i++) {
          b[i] += qk_d3 * r[i];
          f[i] += qk_d3 * mom[i] - g_rm * r[i];  /* G = qk/d^3 (I - 3 r r^T / d^2) */
        }
      }

      double mxb[3], lxf[3];
      cross(mom, b, mxb);
      cross(lever, f, lxf);
      for (int i = 0; i < 3; i++) {
        force[i] += f[i];
        torque[i] += mxb[i] + lxf[i];
      }
    }

    /* SI -> model units */
    for (int i = 0; i < 3; i++) {
      force_out[3 * j + i] = force[i] / c->force_unit_N;
      torque_out[3 * j + i] = torque[i] / torque_unit;
    }
  }
  mj_freeStack(d);
}


static void magnets_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  if (!(capability_bit & mjPLUGIN_PASSIVE)) {
    return;
  }
  const MagnetConfig* c = (const MagnetConfig*)d->plugin_data[instance];
  if (!c) {
    return;
  }
  mj_markStack(d);
  mjtNum* force = mj_stackAllocNum(d, 3 * c->nmag);
  mjtNum* torque = mj_stackAllocNum(d, 3 * c->nmag);
  magnet_wrenches(c, d, force, torque);
  for (int j = 0; j < c->nmag; j++) {
    int site = c->mag_site[j];
    mj_applyFT(m, d, force + 3 * j, torque + 3 * j, d->site_xpos + 3 * site, m->site_bodyid[site],
               d->qfrc_passive);
  }
  mj_freeStack(d);
}


/* For monitoring (bicast_sim.physics.plugin.PluginWrench): the wrench the plugin instance would apply
 * at the site poses now in d (call mj_kinematics first), without applying it. force and torque take
 * 3 * capacity numbers. Returns the number of magnets, or -1 (no such instance, or too many). */
int bicast_magnet_wrench(mjData* d, int instance, double* force, double* torque, int capacity) {
  if (instance < 0 || instance >= d->nplugin) {
    return -1;
  }
  const MagnetConfig* c = (const MagnetConfig*)d->plugin_data[instance];
  if (!c || c->nmag > capacity) {
    return -1;
  }
  magnet_wrenches(c, d, force, torque);
  return c->nmag;
}


mjPLUGIN_LIB_INIT(bicast_magnets) {
  if (mj_version() != mjVERSION_HEADER) {
    /* the mjpPlugin layout may differ: do not register at all */
    mju_warning(PLUGIN_NAME ": built against MuJoCo %d but loaded into MuJoCo %d; not registered",
                mjVERSION_HEADER, mj_version());
    return;
  }
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags |= mjPLUGIN_PASSIVE;
  plugin.nattribute = NATTRIBUTE;
  plugin.attributes = kAttributes;
  plugin.nstate = magnets_nstate;
  plugin.init = magnets_init;
  plugin.destroy = magnets_destroy;
  plugin.reset = magnets_reset;
  plugin.compute = magnets_compute;
  mjp_registerPlugin(&plugin);
}
