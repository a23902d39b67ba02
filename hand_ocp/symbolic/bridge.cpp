// hand_ocp symbolic bridge.
//
// Instantiates Pinocchio's templated algorithms on casadi::SX and serialises the resulting
// expression graphs as casadi::Function files, so that Python can load them with
// casadi.Function.load. Used when the installed Pinocchio has no `pinocchio.casadi` module
// (the PyPI `pin` wheel). Nothing here re-implements an algorithm: rnea, crba,
// computeGeneralizedGravity and forwardKinematics/updateFramePlacements are Pinocchio's own.
//
// usage: bridge URDF OUTDIR GX GY GZ
// writes OUTDIR/{rnea,crba,gravity,body_placements}.casadi and OUTDIR/body_frames.txt
#include <casadi/casadi.hpp>
#include <pinocchio/autodiff/casadi.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

typedef casadi::SX ADScalar;
typedef pinocchio::ModelTpl<ADScalar> ADModel;
typedef ADModel::Data ADData;
typedef Eigen::Matrix<ADScalar, Eigen::Dynamic, 1> ADVector;

static ADVector to_eigen(const casadi::SX& x) {
  ADVector out(x.size1());
  for (casadi_int i = 0; i < x.size1(); ++i) out[i] = x(i);
  return out;
}

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: bridge URDF OUTDIR GX GY GZ" << std::endl;
    return 2;
  }
  const std::string urdf = argv[1], out = argv[2];
  pinocchio::Model model;
  try {
    pinocchio::urdf::buildModel(urdf, model);
  } catch (const std::exception& e) {
    std::cerr << "cannot build a Pinocchio model from " << urdf << ": " << e.what() << std::endl;
    return 3;
  }
  model.gravity.linear() << std::atof(argv[3]), std::atof(argv[4]), std::atof(argv[5]);

  ADModel ad_model = model.cast<ADScalar>();
  ADData ad_data(ad_model);
  const int nq = model.nq, nv = model.nv;
  casadi::SX q = casadi::SX::sym("q", nq), v = casadi::SX::sym("v", nv), a = casadi::SX::sym("a", nv);
  const ADVector qe = to_eigen(q), ve = to_eigen(v), ae = to_eigen(a);

  // Inverse dynamics (recursive Newton-Euler): tau = M(q) a + C(q, v) v + g(q)
  pinocchio::rnea(ad_model, ad_data, qe, ve, ae);
  casadi::SX tau = casadi::SX::zeros(nv);
  for (int i = 0; i < nv; ++i) tau(i) = ad_data.tau[i];
  casadi::Function("rnea", {q, v, a}, {tau}, {"q", "v", "a"}, {"tau"}).save(out + "/rnea.casadi");

  // Joint-space inertia matrix (composite rigid body algorithm). Pinocchio fills the upper
  // triangle only; the strict lower triangle is mirrored here.
  pinocchio::crba(ad_model, ad_data, qe);
  casadi::SX M = casadi::SX::zeros(nv, nv);
  for (int i = 0; i < nv; ++i)
    for (int j = i; j < nv; ++j) {
      M(i, j) = ad_data.M(i, j);
      M(j, i) = ad_data.M(i, j);
    }
  casadi::Function("mass_matrix", {q}, {M}, {"q"}, {"M"}).save(out + "/crba.casadi");

  // Generalised gravity g(q)
  pinocchio::computeGeneralizedGravity(ad_model, ad_data, qe);
  casadi::SX g = casadi::SX::zeros(nv);
  for (int i = 0; i < nv; ++i) g(i) = ad_data.g[i];
  casadi::Function("gravity", {q}, {g}, {"q"}, {"g"}).save(out + "/gravity.casadi");

  // World placement of every BODY frame (one per URDF link)
  pinocchio::forwardKinematics(ad_model, ad_data, qe);
  pinocchio::updateFramePlacements(ad_model, ad_data);
  std::vector<std::size_t> bodies;
  for (std::size_t f = 0; f < model.frames.size(); ++f)
    if (model.frames[f].type == pinocchio::BODY) bodies.push_back(f);
  const casadi_int nb = static_cast<casadi_int>(bodies.size());
  casadi::SX p = casadi::SX::zeros(3, nb), R = casadi::SX::zeros(3, 3 * nb);
  std::ofstream names(out + "/body_frames.txt");
  for (casadi_int k = 0; k < nb; ++k) {
    const auto& oMf = ad_data.oMf[bodies[k]];
    names << model.frames[bodies[k]].name << "\n";
    for (int r = 0; r < 3; ++r) {
      p(r, k) = oMf.translation()[r];
      for (int c = 0; c < 3; ++c) R(r, 3 * k + c) = oMf.rotation()(r, c);
    }
  }
  casadi::Function("body_placements", {q}, {p, R}, {"q"}, {"p", "R"}).save(out + "/body_placements.casadi");
  std::cout << "bridge: nq=" << nq << " nv=" << nv << " bodies=" << nb << std::endl;
  return 0;
}
