#include "sim/world.h"

#include <box2d/box2d.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include "common/math.h"
#include "sim/box2d_timer.h"

namespace shark::sim {

namespace {

// Links box2d_timer.cpp's no-op timers in (they replace Box2D's by ELF
// interposition; nothing calls them by name).
[[gnu::used]] bool (*const kBox2dTimers)() = &box2d_timers_are_noops;

constexpr double kGravity = 9.81;               // m/s^2
constexpr double kSmallConeRadius = 0.228 / 2;  // m, FS small cone base 228 mm
constexpr double kBigConeRadius = 0.285 / 2;    // m, FS big cone base 285 mm
constexpr float kCarConeFriction = 0.4f;        // body panel on cone plastic (estimate)
constexpr float kCarConeRestitution = 0.1f;     // soft cones barely bounce (estimate)

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sim::World: " + what);
}

void validate(const VehicleParams& p, const WorldConfig& c) {
  require(p.mass_kg > 0.0, "vehicle.mass_kg must be > 0");
  require(p.yaw_inertia_kgm2 > 0.0, "vehicle.yaw_inertia_kgm2 must be > 0");
  require(p.wheelbase_m > 0.0, "vehicle.wheelbase_m must be > 0");
  require(p.cg_to_front_m > 0.0 && p.cg_to_front_m < p.wheelbase_m,
          "vehicle.cg_to_front_m must be inside (0, wheelbase_m)");
  require(p.cg_height_m >= 0.0, "vehicle.cg_height_m must be >= 0");
  require(p.body_length_m > 0.0 && p.body_width_m > 0.0, "vehicle body size must be > 0");
  require(p.cornering_stiffness_front_npr > 0.0 && p.cornering_stiffness_rear_npr > 0.0,
          "vehicle cornering stiffnesses must be > 0");
  require(p.mu > 0.0, "vehicle.mu must be > 0");
  require(p.mu_slide_ratio > 0.0 && p.mu_slide_ratio <= 1.0,
          "vehicle.mu_slide_ratio must be in (0, 1]");
  require(p.max_drive_force_n >= 0.0 && p.max_power_w >= 0.0 && p.max_brake_force_n >= 0.0,
          "vehicle drive/brake limits must be >= 0");
  require(p.drivetrain_efficiency > 0.0 && p.drivetrain_efficiency <= 1.0,
          "vehicle.drivetrain_efficiency must be in (0, 1]");
  require(p.brake_bias_front >= 0.0 && p.brake_bias_front <= 1.0,
          "vehicle.brake_bias_front must be in [0, 1]");
  require(p.aero_balance_front >= 0.0 && p.aero_balance_front <= 1.0,
          "vehicle.aero_balance_front must be in [0, 1]");
  require(p.air_density_kgpm3 >= 0.0 && p.drag_area_m2 >= 0.0 && p.downforce_area_m2 >= 0.0 &&
              p.rolling_resistance >= 0.0,
          "vehicle resistance coefficients must be >= 0");
  require(p.max_steer_rad > 0.0 && p.max_steer_rate_radps > 0.0,
          "vehicle steering limits must be > 0");
  require(p.steer_time_constant_s >= 0.0 && p.actuation_delay_s >= 0.0,
          "vehicle steering time constant and delay must be >= 0");
  require(c.dt_s > 0.0 && c.dt_s <= 0.01, "world.dt_s must be in (0, 0.01]");
  require(c.cone_mass_kg > 0.0 && c.big_cone_mass_kg > 0.0, "world cone masses must be > 0");
  require(c.cone_ground_friction >= 0.0, "world.cone_ground_friction must be >= 0");
  require(c.doo_displacement_m > 0.0 && c.doo_impulse_ns > 0.0, "world DOO thresholds must be > 0");
  require(c.velocity_iterations >= 1 && c.position_iterations >= 1,
          "world solver iterations must be >= 1");
}

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a;
}

double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

void fnv1a(std::uint64_t& h, const void* data, std::size_t n) {
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
}
void fnv1a(std::uint64_t& h, double v) { fnv1a(h, &v, sizeof v); }

}  // namespace

// Box2D side of the world. Body user data holds cone index + 1 (0 = car or
// ground).
//
// Performance: Box2D walks its whole body and joint lists every step, so 300
// resting cone bodies would cost more than the car. A cone therefore only has
// a Box2D body while something could touch it: bodies are made for the cones
// near the car (or near a sliding cone) and removed again once they rest far
// from it. A uniform grid of the resting cones finds the nearby ones. The
// sequence of creations is a function of the state, so runs stay deterministic.
struct World::Impl : public b2ContactListener {
  b2World world{b2Vec2(0.0f, 0.0f)};
  b2Body* ground = nullptr;
  b2Body* car = nullptr;
  std::vector<ConeStatus>* cones = nullptr;
  std::vector<double> radius;  // m, per cone
  std::vector<double> mass;    // kg, per cone
  double ground_friction = 0.0;
  std::vector<b2Body*> body;          // per cone; nullptr while it has none
  std::vector<std::size_t> embodied;  // cones that have a body
  // Cones touched since they last slept: the only ones whose ConeStatus can
  // change, so the per-step work does not grow with the track.
  std::vector<std::size_t> active;
  std::vector<char> is_active;

  // Grid of cones without a body, by their resting position.
  static constexpr double kCell = 2.0;  // m
  double gx0 = 0.0, gy0 = 0.0;
  int gnx = 0, gny = 0;
  std::vector<std::vector<std::size_t>> cells;
  std::vector<int> cell_of;  // per cone, -1 while embodied

  // The car is re-queried after it moved kRequery; a cone within its reach
  // plus that distance plus margin gets a body before it can be touched.
  static constexpr double kRequery = 0.25;  // m
  double car_reach = 0.0;                   // m, CoG to farthest body corner
  double qx = 0.0, qy = 0.0;
  bool queried = false;
  std::vector<double> cone_qx, cone_qy;  // where an active cone last queried

  static std::size_t cone_of(b2Body* b) {
    return static_cast<std::size_t>(b->GetUserData().pointer);
  }

  int cell_index(double x, double y) const {
    const int ix = std::clamp(static_cast<int>(std::floor((x - gx0) / kCell)), 0, gnx - 1);
    const int iy = std::clamp(static_cast<int>(std::floor((y - gy0) / kCell)), 0, gny - 1);
    return iy * gnx + ix;
  }

  void grid_insert(std::size_t i) {
    const int c = cell_index((*cones)[i].x_m, (*cones)[i].y_m);
    cells[c].push_back(i);
    cell_of[i] = c;
  }

  void grid_remove(std::size_t i) {
    auto& v = cells[cell_of[i]];
    const auto it = std::find(v.begin(), v.end(), i);
    *it = v.back();
    v.pop_back();
    cell_of[i] = -1;
  }

  void embody(std::size_t i) {
    const ConeStatus& st = (*cones)[i];
    b2BodyDef def;
    def.type = b2_dynamicBody;
    def.position.Set(static_cast<float>(st.x_m), static_cast<float>(st.y_m));
    def.awake = false;  // a resting cone stays asleep until something touches it
    def.allowSleep = true;
    def.userData.pointer = static_cast<uintptr_t>(i + 1);
    b2Body* b = world.CreateBody(&def);
    b2CircleShape circle;
    circle.m_radius = static_cast<float>(radius[i]);
    b2FixtureDef fix;
    fix.shape = &circle;
    fix.density = 1.0f;
    fix.friction = 0.5f;
    fix.restitution = 0.1f;
    b->CreateFixture(&fix);
    b2MassData md;
    md.mass = static_cast<float>(mass[i]);
    md.center.SetZero();
    md.I = static_cast<float>(0.5 * mass[i] * radius[i] * radius[i]);  // solid disc
    b->SetMassData(&md);
    b->SetAwake(false);
    // Coulomb friction of the base on the asphalt; the torque limit is that
    // of a uniformly loaded disc (2/3 mu m g R).
    b2FrictionJointDef jd;
    jd.Initialize(ground, b, b->GetPosition());
    const double fmax = ground_friction * mass[i] * kGravity;
    jd.maxForce = static_cast<float>(fmax);
    jd.maxTorque = static_cast<float>(2.0 / 3.0 * fmax * radius[i]);
    world.CreateJoint(&jd);
    body[i] = b;
    grid_remove(i);
    embodied.push_back(i);
  }

  void disembody(std::size_t k) {
    const std::size_t i = embodied[k];
    world.DestroyBody(body[i]);  // also destroys its joint and contacts
    body[i] = nullptr;
    embodied[k] = embodied.back();
    embodied.pop_back();
    grid_insert(i);
  }

  // Gives a body to every body-less cone within reach of (x, y).
  void query(double x, double y, double reach) {
    if (gnx == 0) return;
    const int c0 = cell_index(x - reach, y - reach);
    const int c1 = cell_index(x + reach, y + reach);
    const int ix0 = c0 % gnx, iy0 = c0 / gnx, ix1 = c1 % gnx, iy1 = c1 / gnx;
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        auto& v = cells[iy * gnx + ix];
        for (std::size_t k = 0; k < v.size();) {
          const std::size_t i = v[k];
          const double d = norm2d((*cones)[i].x_m - x, (*cones)[i].y_m - y);
          if (d <= reach + radius[i]) {
            embody(i);  // removes v[k]; the next cone moved into slot k
          } else {
            ++k;
          }
        }
      }
    }
  }

  void activate(b2Body* b) {
    const std::size_t id = cone_of(b);
    if (id == 0 || is_active[id - 1]) return;
    is_active[id - 1] = 1;
    // Bodies cannot be made inside Box2D's callbacks: prepare() queries
    // around this cone before the next step.
    cone_qx[id - 1] = std::numeric_limits<double>::infinity();
    active.push_back(id - 1);
  }

  void BeginContact(b2Contact* contact) override {
    activate(contact->GetFixtureA()->GetBody());
    activate(contact->GetFixtureB()->GetBody());
  }

  void PostSolve(b2Contact* contact, const b2ContactImpulse* impulse) override {
    double max_n = 0.0;
    for (int i = 0; i < impulse->count; ++i) {
      max_n = std::max(max_n, static_cast<double>(impulse->normalImpulses[i]));
    }
    for (b2Body* b : {contact->GetFixtureA()->GetBody(), contact->GetFixtureB()->GetBody()}) {
      const std::size_t id = cone_of(b);
      if (id == 0) continue;
      ConeStatus& c = (*cones)[id - 1];
      c.max_impulse_ns = std::max(c.max_impulse_ns, max_n);
    }
  }

  // Before a step: bodies for the cones the car (or a sliding cone) could
  // reach during it; bodies of resting cones far from the car go.
  void prepare(double car_x, double car_y) {
    const double reach = car_reach + 2.0 * kRequery + 0.3;
    if (!queried || norm2d(car_x - qx, car_y - qy) > kRequery) {
      qx = car_x;
      qy = car_y;
      queried = true;
      query(qx, qy, reach);
      // While any cone slides, keep every body: a resting cone far from the
      // car may be the one it is about to hit.
      for (std::size_t k = 0; active.empty() && k < embodied.size();) {
        const std::size_t i = embodied[k];
        const double d = norm2d((*cones)[i].x_m - car_x, (*cones)[i].y_m - car_y);
        if (!is_active[i] && !body[i]->IsAwake() && d > reach + 1.0) {
          disembody(k);
        } else {
          ++k;
        }
      }
    }
    for (std::size_t k = 0; k < active.size(); ++k) {
      const std::size_t i = active[k];
      const ConeStatus& c = (*cones)[i];
      if (norm2d(c.x_m - cone_qx[i], c.y_m - cone_qy[i]) > kRequery) {
        cone_qx[i] = c.x_m;
        cone_qy[i] = c.y_m;
        query(c.x_m, c.y_m, 2.0 * kRequery + 0.3);
      }
    }
  }
};

World::World(const tracks::Track& track, const VehicleParams& vehicle, const WorldConfig& cfg)
    : impl_(std::make_unique<Impl>()), params_(vehicle), cfg_(cfg) {
  validate(params_, cfg_);
  Impl& im = *impl_;
  im.cones = &cones_;
  im.world.SetAllowSleeping(true);
  // Cones are dynamic-vs-dynamic and the car moves < 5 cm per step, so
  // time-of-impact sub-stepping would only cost time.
  im.world.SetContinuousPhysics(false);
  im.world.SetContactListener(&im);

  b2BodyDef gdef;
  gdef.type = b2_staticBody;
  im.ground = im.world.CreateBody(&gdef);

  // Car: body origin at the CoG; the box is centred on mid-wheelbase.
  b2BodyDef cdef;
  cdef.type = b2_dynamicBody;
  cdef.position.Set(static_cast<float>(track.start.x_m), static_cast<float>(track.start.y_m));
  cdef.angle = static_cast<float>(track.start.yaw_rad);
  cdef.allowSleep = false;
  cdef.userData.pointer = 0;
  im.car = im.world.CreateBody(&cdef);
  b2PolygonShape box;
  const double box_cx = 0.5 * (params_.cg_to_front_m - params_.lr());
  const double half_l = 0.5 * params_.body_length_m;
  const double half_w = 0.5 * params_.body_width_m;
  box.SetAsBox(static_cast<float>(half_l), static_cast<float>(half_w),
               b2Vec2(static_cast<float>(box_cx), 0.0f), 0.0f);
  im.car_reach = norm2d(std::abs(box_cx) + half_l, half_w);
  b2FixtureDef cfix;
  cfix.shape = &box;
  cfix.density = 1.0f;
  cfix.friction = kCarConeFriction;
  cfix.restitution = kCarConeRestitution;
  im.car->CreateFixture(&cfix);
  // After the fixture, which would otherwise reset the mass from density.
  b2MassData md;
  md.mass = static_cast<float>(params_.mass_kg);
  md.center.SetZero();
  md.I = static_cast<float>(params_.yaw_inertia_kgm2);
  im.car->SetMassData(&md);

  const std::size_t n = track.cones.size();
  cones_.reserve(n);
  im.ground_friction = cfg_.cone_ground_friction;
  double xmin = 0.0, xmax = 0.0, ymin = 0.0, ymax = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const tracks::Cone& tc = track.cones[i];
    require(std::isfinite(tc.x_m) && std::isfinite(tc.y_m),
            "cone " + std::to_string(i) + " has a non-finite position");
    const bool big = tc.role == tracks::ConeRole::BigOrange;
    im.radius.push_back(big ? kBigConeRadius : kSmallConeRadius);
    im.mass.push_back(big ? cfg_.big_cone_mass_kg : cfg_.cone_mass_kg);
    ConeStatus st;
    st.x_m = st.x0_m = tc.x_m;
    st.y_m = st.y0_m = tc.y_m;
    st.role = tc.role;
    cones_.push_back(st);
    xmin = i == 0 ? tc.x_m : std::min(xmin, tc.x_m);
    xmax = i == 0 ? tc.x_m : std::max(xmax, tc.x_m);
    ymin = i == 0 ? tc.y_m : std::min(ymin, tc.y_m);
    ymax = i == 0 ? tc.y_m : std::max(ymax, tc.y_m);
  }
  im.body.assign(n, nullptr);
  im.is_active.assign(n, 0);
  im.cone_qx.assign(n, 0.0);
  im.cone_qy.assign(n, 0.0);
  im.cell_of.assign(n, -1);
  if (n > 0) {
    // Cones that leave the grid's box are kept in its border cells.
    const double margin = 10.0;
    im.gx0 = xmin - margin;
    im.gy0 = ymin - margin;
    im.gnx = static_cast<int>(std::ceil((xmax - xmin + 2.0 * margin) / Impl::kCell));
    im.gny = static_cast<int>(std::ceil((ymax - ymin + 2.0 * margin) / Impl::kCell));
    require(static_cast<double>(im.gnx) * im.gny < 5e7, "cones spread over too large an area (" +
                                                            std::to_string(xmax - xmin) + " m x " +
                                                            std::to_string(ymax - ymin) + " m)");
    im.cells.resize(static_cast<std::size_t>(im.gnx) * im.gny);
    for (std::size_t i = 0; i < n; ++i) im.grid_insert(i);
  }

  state_.x_m = track.start.x_m;
  state_.y_m = track.start.y_m;
  state_.yaw_rad = wrap_angle(track.start.yaw_rad);
  compute_forces(params_, state_, input_, &state_);
}

World::~World() = default;

void World::command(const autonomy::ControlCommand& cmd) {
  pending_.emplace_back(time_s_ + params_.actuation_delay_s, cmd);
}

void World::step() {
  Impl& im = *impl_;
  const double dt = cfg_.dt_s;
  new_doo_.clear();

  // Commands whose delay has passed reach the actuators (half a step of slack
  // so a delay that is a multiple of dt lands on that step despite rounding).
  while (!pending_.empty() && pending_.front().first <= time_s_ + 0.5 * dt) {
    active_ = pending_.front().second;
    pending_.pop_front();
  }
  const double max_steer = params_.max_steer_rad;
  input_.steer_rad = std::clamp(finite_or(active_.steer_rad, 0.0), -max_steer, max_steer);
  input_.throttle = std::clamp(finite_or(active_.throttle, 0.0), 0.0, 1.0);
  input_.brake = std::clamp(finite_or(active_.brake, 0.0), 0.0, 1.0);
  if (active_.ebs) {
    input_.throttle = 0.0;
    input_.brake = 1.0;
  }

  // Steering actuator: first-order lag (exact discretisation), then the rate
  // limit, then the end stops.
  {
    const double tau = params_.steer_time_constant_s;
    const double gain = tau > 0.0 ? -std::expm1(-dt / tau) : 1.0;
    const double lagged = state_.steer_rad + (input_.steer_rad - state_.steer_rad) * gain;
    const double max_step = params_.max_steer_rate_radps * dt;
    const double change = std::clamp(lagged - state_.steer_rad, -max_step, max_step);
    state_.steer_rad = std::clamp(state_.steer_rad + change, -max_steer, max_steer);
  }

  // state_ holds the pose and velocity read at the end of the last step.
  b2Body* car = im.car;
  im.prepare(state_.x_m, state_.y_m);
  const BodyForces f = compute_forces(params_, state_, input_, &state_);
  {
    const double c = std::cos(state_.yaw_rad);
    const double s = std::sin(state_.yaw_rad);
    car->ApplyForceToCenter(b2Vec2(static_cast<float>(c * f.fx_n - s * f.fy_n),
                                   static_cast<float>(s * f.fx_n + c * f.fy_n)),
                            true);
    car->ApplyTorque(static_cast<float>(f.mz_nm), true);
  }
  // What an accelerometer at the CoG reads: the applied (non-gravity) force
  // per mass, body frame. Cone impacts are not included.
  state_.ax_mps2 = f.fx_n / params_.mass_kg;
  state_.ay_mps2 = f.fy_n / params_.mass_kg;

  im.world.Step(static_cast<float>(dt), cfg_.velocity_iterations, cfg_.position_iterations);
  ++steps_;
  time_s_ = static_cast<double>(steps_) * dt;

  // Keep Box2D's float angle small over many laps.
  if (std::abs(car->GetAngle()) > 4.0 * std::numbers::pi) {
    car->SetTransform(car->GetPosition(), static_cast<float>(wrap_angle(car->GetAngle())));
  }

  {
    const b2Vec2 p = car->GetPosition();
    const b2Vec2 v = car->GetLinearVelocity();
    const double yaw = car->GetAngle();
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    state_.x_m = p.x;
    state_.y_m = p.y;
    state_.yaw_rad = wrap_angle(yaw);
    state_.vx_mps = c * v.x + s * v.y;
    state_.vy_mps = -s * v.x + c * v.y;
    state_.yaw_rate_radps = car->GetAngularVelocity();
  }

  // Only touched cones can have moved; asleep again -> dropped from the list.
  for (std::size_t k = 0; k < im.active.size();) {
    const std::size_t i = im.active[k];
    const b2Body* b = im.body[i];
    ConeStatus& c = cones_[i];
    const b2Vec2 p = b->GetPosition();
    c.x_m = p.x;
    c.y_m = p.y;
    if (!c.down_or_out) {
      const double moved = norm2d(c.x_m - c.x0_m, c.y_m - c.y0_m);
      if (moved > cfg_.doo_displacement_m || c.max_impulse_ns > cfg_.doo_impulse_ns) {
        c.down_or_out = true;
        c.doo_time_s = time_s_;
        new_doo_.push_back(i);
      }
    }
    if (!b->IsAwake() && b->GetContactList() == nullptr) {
      im.is_active[i] = 0;
      im.active[k] = im.active.back();
      im.active.pop_back();
    } else {
      ++k;
    }
  }
  if (new_doo_.size() > 1) std::sort(new_doo_.begin(), new_doo_.end());
}

std::uint64_t World::state_hash() const {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const VehicleState& s = state_;
  for (double v : {s.x_m, s.y_m, s.yaw_rad, s.vx_mps, s.vy_mps, s.yaw_rate_radps, s.steer_rad,
                   s.ax_mps2, s.ay_mps2, s.alpha_front_rad, s.alpha_rear_rad, s.fx_front_n,
                   s.fx_rear_n, s.fy_front_n, s.fy_rear_n, s.fz_front_n, s.fz_rear_n}) {
    fnv1a(h, v);
  }
  for (const ConeStatus& c : cones_) {
    fnv1a(h, c.x_m);
    fnv1a(h, c.y_m);
  }
  fnv1a(h, time_s_);
  return h;
}

}  // namespace shark::sim
