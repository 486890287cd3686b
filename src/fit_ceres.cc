// intomo — the Ceres bridge: one least-squares problem over the knot states
// of a chain of quintic Hermite segments (DESIGN.md, stage 4).
//
// Parameter blocks: one per knot, [p(3), v(3), a(3)], and one for k.
// Residuals: one per contour sample, sqrt(w) (k P - sqrt(|V|^2 + eps^2)),
// touching the two knots of its segment; nine per segment for the jerk
// integral (3-point Gauss-Legendre, exact for the quadratic jerk of a
// quintic), weighted by jerk_weight h^4 so that the smoothing acts alike on
// long and short segments. x(t) is linear in the knot states, so every Jacobian is
// analytic: the coefficients come from intomo_hermite_weights().
#include <ceres/ceres.h>
#include <glog/logging.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <vector>

extern "C" {
#include "fit_ceres.h"
}

namespace {

constexpr int kKnotSize = 9;

// Coefficients of one knot's p, v, a in a derivative of x at one instant.
struct KnotCoefficients {
  double p, v, a;
};

// The n-th time derivative at normalised time s of a segment of length h,
// as coefficients on its start and end knots.
void DerivativeCoefficients(double s, double h, int n, KnotCoefficients* start,
                            KnotCoefficients* end) {
  double w[6];
  intomo_hermite_weights(s, n, w);
  const double scale = 1.0 / std::pow(h, n);
  start->p = scale * w[0];
  start->v = scale * w[1] * h;
  start->a = scale * w[2] * h * h;
  end->a = scale * w[3] * h * h;
  end->v = scale * w[4] * h;
  end->p = scale * w[5];
}

void Combine(const KnotCoefficients& c0, const double* k0, const KnotCoefficients& c1,
             const double* k1, double out[3]) {
  for (int d = 0; d < 3; d++) {
    out[d] = c0.p * k0[d] + c0.v * k0[3 + d] + c0.a * k0[6 + d] + c1.p * k1[d] +
             c1.v * k1[3 + d] + c1.a * k1[6 + d];
  }
}

// sqrt(w) (k P - |V|_eps) for one contour sample.
class SpeedResidual final : public ceres::SizedCostFunction<1, kKnotSize, kKnotSize, 1> {
 public:
  SpeedResidual(double s, double h, double feature, double weight_s, double epsilon)
      : feature_(feature), sqrt_weight_(std::sqrt(weight_s)), epsilon_(epsilon) {
    DerivativeCoefficients(s, h, 1, &c0_, &c1_);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* k0 = parameters[0];
    const double* k1 = parameters[1];
    const double k = parameters[2][0];
    double v[3];
    Combine(c0_, k0, c1_, k1, v);
    const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + epsilon_ * epsilon_);
    residuals[0] = sqrt_weight_ * (k * feature_ - speed);
    if (!jacobians) return std::isfinite(residuals[0]);
    const KnotCoefficients* coefficients[2] = {&c0_, &c1_};
    for (int b = 0; b < 2; b++) {
      double* j = jacobians[b];
      if (!j) continue;
      for (int d = 0; d < 3; d++) {
        const double g = -sqrt_weight_ * v[d] / speed;
        j[d] = g * coefficients[b]->p;
        j[3 + d] = g * coefficients[b]->v;
        j[6 + d] = g * coefficients[b]->a;
      }
    }
    if (jacobians[2]) jacobians[2][0] = sqrt_weight_ * feature_;
    return std::isfinite(residuals[0]);
  }

 private:
  KnotCoefficients c0_{}, c1_{};
  double feature_, sqrt_weight_, epsilon_;
};

// sqrt(lambda h w_q) x'''(s_q) at the three Gauss-Legendre nodes.
class JerkResidual final : public ceres::SizedCostFunction<9, kKnotSize, kKnotSize> {
 public:
  JerkResidual(double h, double lambda) {
    static const double kHalfSpread = 0.3872983346207417;  // sqrt(3/5) / 2
    const double nodes[3] = {0.5 - kHalfSpread, 0.5, 0.5 + kHalfSpread};
    const double weights[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
    for (int q = 0; q < 3; q++) {
      DerivativeCoefficients(nodes[q], h, 3, &c0_[q], &c1_[q]);
      scale_[q] = std::sqrt(lambda * h * weights[q]);
    }
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    for (int q = 0; q < 3; q++) {
      double jerk[3];
      Combine(c0_[q], parameters[0], c1_[q], parameters[1], jerk);
      for (int d = 0; d < 3; d++) residuals[3 * q + d] = scale_[q] * jerk[d];
    }
    if (!jacobians) return true;
    for (int b = 0; b < 2; b++) {
      double* j = jacobians[b];
      if (!j) continue;
      std::memset(j, 0, sizeof(double) * 9 * kKnotSize);
      for (int q = 0; q < 3; q++) {
        const KnotCoefficients& c = b == 0 ? c0_[q] : c1_[q];
        for (int d = 0; d < 3; d++) {
          double* row = j + (3 * q + d) * kKnotSize;
          row[d] = scale_[q] * c.p;
          row[3 + d] = scale_[q] * c.v;
          row[6 + d] = scale_[q] * c.a;
        }
      }
    }
    return true;
  }

 private:
  KnotCoefficients c0_[3]{}, c1_[3]{};
  double scale_[3]{};
};

bool Finite(const double* v, size_t n) {
  for (size_t i = 0; i < n; i++)
    if (!std::isfinite(v[i])) return false;
  return true;
}

intomo_status Validate(const intomo_fit_problem* p, const intomo_trajectory* t,
                       intomo_error* err) {
  if (!p || !t || !t->knots || t->knot_count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no problem or trajectory");
  if (intomo_trajectory_check(t, err) != INTOMO_OK) return INTOMO_ERR_INVALID_ARGUMENT;
  if (p->sample_count == 0 || !p->time_s || !p->feature || !p->weight_s)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no contour samples");
  if (!Finite(p->time_s, p->sample_count) || !Finite(p->feature, p->sample_count) ||
      !Finite(p->weight_s, p->sample_count))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: contour samples not finite");
  for (size_t j = 0; j < p->sample_count; j++) {
    if (p->weight_s[j] < 0.0)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: negative sample weight");
  }
  if (!(std::isfinite(p->k_m_per_s) && p->k_m_per_s > 0.0) ||
      !(std::isfinite(p->jerk_weight) && p->jerk_weight >= 0.0) ||
      !(std::isfinite(p->speed_epsilon_m_per_s) && p->speed_epsilon_m_per_s > 0.0) ||
      p->max_iterations < 1 || !(p->max_solve_time_s > 0.0))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: solver settings out of range");
  return INTOMO_OK;
}

intomo_status Solve(const intomo_fit_problem* p, intomo_trajectory* t,
                    intomo_fit_solution* solution, intomo_error* err) {
  const size_t knot_count = t->knot_count;
  std::vector<double> states(knot_count * kKnotSize);
  for (size_t i = 0; i < knot_count; i++) {
    const intomo_knot& k = t->knots[i];
    double* s = &states[i * kKnotSize];
    std::memcpy(s, k.position_m, sizeof k.position_m);
    std::memcpy(s + 3, k.velocity_m_per_s, sizeof k.velocity_m_per_s);
    std::memcpy(s + 6, k.acceleration_m_per_s2, sizeof k.acceleration_m_per_s2);
  }
  double k_value = p->k_m_per_s;

  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  size_t segment = 0;
  for (size_t j = 0; j < p->sample_count; j++) {
    if (p->weight_s[j] == 0.0) continue;
    const double time = p->time_s[j];
    while (segment + 2 < knot_count && time >= t->knots[segment + 1].time_s) segment++;
    const double t0 = t->knots[segment].time_s, t1 = t->knots[segment + 1].time_s;
    double s = (time - t0) / (t1 - t0);
    s = s < 0.0 ? 0.0 : s > 1.0 ? 1.0 : s;
    problem.AddResidualBlock(
        new SpeedResidual(s, t1 - t0, p->feature[j], p->weight_s[j], p->speed_epsilon_m_per_s),
        nullptr, &states[segment * kKnotSize], &states[(segment + 1) * kKnotSize], &k_value);
  }
  if (p->jerk_weight > 0.0) {
    for (size_t i = 0; i + 1 < knot_count; i++) {
      const double h = t->knots[i + 1].time_s - t->knots[i].time_s;
      problem.AddResidualBlock(new JerkResidual(h, p->jerk_weight * h * h * h * h), nullptr,
          &states[i * kKnotSize], &states[(i + 1) * kKnotSize]);
    }
  }
  double* first = &states[0];
  double* last = &states[(knot_count - 1) * kKnotSize];
  for (double* block : {first, last}) {
    if (!problem.HasParameterBlock(block)) problem.AddParameterBlock(block, kKnotSize);
  }
  if (!problem.HasParameterBlock(&k_value)) problem.AddParameterBlock(&k_value, 1);
  problem.SetParameterBlockConstant(first);
  if (p->end_free) {
    problem.SetManifold(last, new ceres::SubsetManifold(kKnotSize, {0, 1, 2}));
  } else {
    problem.SetParameterBlockConstant(last);
  }
  if (p->k_free) {
    problem.SetParameterLowerBound(&k_value, 0, 1e-9);
  } else {
    problem.SetParameterBlockConstant(&k_value);
  }
  for (size_t i = 1; i + 1 < knot_count; i++) {
    if (!problem.HasParameterBlock(&states[i * kKnotSize]))
      problem.AddParameterBlock(&states[i * kKnotSize], kKnotSize);
  }

  ceres::Solver::Options options;
  options.max_num_iterations = p->max_iterations;
  options.max_solver_time_in_seconds = p->max_solve_time_s;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.num_threads = 1;
  if (knot_count > 6) {
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.sparse_linear_algebra_library_type =
        ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)
            ? ceres::SUITE_SPARSE
            : ceres::EIGEN_SPARSE;
  } else {
    options.linear_solver_type = ceres::DENSE_QR;
  }
  std::string why;
  if (!options.IsValid(&why))
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "fit: solver options rejected: %s",
                            why.c_str());

  ceres::Solver::Summary summary;
  const auto started = std::chrono::steady_clock::now();
  ceres::Solve(options, &problem, &summary);
  const auto finished = std::chrono::steady_clock::now();

  solution->k_m_per_s = k_value;
  solution->iterations = static_cast<int>(summary.iterations.size() > 0
                                              ? summary.iterations.size() - 1
                                              : 0);
  solution->solve_time_s = std::chrono::duration<double>(finished - started).count();
  solution->converged = summary.termination_type == ceres::CONVERGENCE;
  std::snprintf(solution->termination, sizeof solution->termination, "%s: %s",
                ceres::TerminationTypeToString(summary.termination_type),
                summary.message.c_str());
  if (summary.termination_type == ceres::FAILURE ||
      summary.termination_type == ceres::USER_FAILURE || !Finite(states.data(), states.size()) ||
      !std::isfinite(summary.final_cost))
    return intomo_error_set(err, INTOMO_ERR_FIT, "fit: the solver failed (%s)",
                            solution->termination);
  for (size_t i = 0; i < knot_count; i++) {
    intomo_knot& k = t->knots[i];
    const double* s = &states[i * kKnotSize];
    std::memcpy(k.position_m, s, sizeof k.position_m);
    std::memcpy(k.velocity_m_per_s, s + 3, sizeof k.velocity_m_per_s);
    std::memcpy(k.acceleration_m_per_s2, s + 6, sizeof k.acceleration_m_per_s2);
  }
  return INTOMO_OK;
}

}  // namespace

extern "C" intomo_status intomo_fit_ceres_solve(const intomo_fit_problem* problem,
                                                intomo_trajectory* trajectory,
                                                intomo_fit_solution* solution,
                                                intomo_error* err) {
  try {
    intomo_status status = Validate(problem, trajectory, err);
    if (status != INTOMO_OK) return status;
    if (!solution)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "fit: no solution struct given");
    std::memset(solution, 0, sizeof *solution);
    // Ceres logs through glog; keep its warnings off the user's terminal.
    FLAGS_minloglevel = google::GLOG_ERROR;
    return Solve(problem, trajectory, solution, err);
  } catch (const std::bad_alloc&) {
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "fit: out of memory");
  } catch (const std::exception& e) {
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "fit: unexpected error: %s", e.what());
  } catch (...) {
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "fit: unexpected error");
  }
}
