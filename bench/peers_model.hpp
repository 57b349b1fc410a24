/* The peers' model, read from the text file bench/peers.py writes (model_text) from the Pinocchio
 * model of the robot's URDF, so that every C++ peer program (bench/pin_sx.cpp, bench/pin_cg.cpp)
 * builds exactly the model the Python side checks against (every number printed with repr: it
 * round-trips).
 *
 * One record a line:
 *   gravity gx gy gz                      world axes
 *   joint NAME TYPE PARENT ax ay az  R(9, row-major) p(3)  m cx cy cz  Ixx Ixy Iyy Ixz Iyz Izz  armature
 *       TYPE: RX RY RZ RU (revolute about the unaligned axis a), PX PY PZ PU (prismatic); R p: the
 *       joint's placement in its parent joint's frame; the body inertia in the joint frame (mass,
 *       centre of mass, rotational inertia about the centre of mass); armature added by crba, rnea, aba
 *   tip PARENT R(9) p(3)                  the tool frame: parent joint, placement in that joint's frame
 */
#pragma once

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"

namespace peers {

struct ModelFile {
  pinocchio::Model model;
  pinocchio::FrameIndex tip = 0;
};

inline pinocchio::SE3 read_se3(std::istringstream &ls) {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) ls >> R(i, j);
  for (int i = 0; i < 3; ++i) ls >> p(i);
  return pinocchio::SE3(R, p);
}

inline pinocchio::JointIndex add_joint(pinocchio::Model &model, pinocchio::JointIndex parent, const std::string &type,
                                       const Eigen::Vector3d &axis, const pinocchio::SE3 &placement,
                                       const std::string &name) {
  namespace pin = pinocchio;
  if (type == "RX") return model.addJoint(parent, pin::JointModelRX(), placement, name);
  if (type == "RY") return model.addJoint(parent, pin::JointModelRY(), placement, name);
  if (type == "RZ") return model.addJoint(parent, pin::JointModelRZ(), placement, name);
  if (type == "RU") return model.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), placement, name);
  if (type == "PX") return model.addJoint(parent, pin::JointModelPX(), placement, name);
  if (type == "PY") return model.addJoint(parent, pin::JointModelPY(), placement, name);
  if (type == "PZ") return model.addJoint(parent, pin::JointModelPZ(), placement, name);
  if (type == "PU") return model.addJoint(parent, pin::JointModelPrismaticUnaligned(axis), placement, name);
  throw std::runtime_error("unsupported joint type " + type);
}

inline ModelFile read_model(const std::string &path) {
  namespace pin = pinocchio;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read model file " + path);
  ModelFile mf;
  pin::Model &model = mf.model;
  std::vector<double> armature;
  std::string line, key;
  bool have_tip = false;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    if (!(ls >> key) || key[0] == '#') continue;
    if (key == "gravity") {
      Eigen::Vector3d g;
      ls >> g(0) >> g(1) >> g(2);
      model.gravity = pin::Motion(g, Eigen::Vector3d::Zero());
    } else if (key == "joint") {
      std::string name, type;
      int parent;
      Eigen::Vector3d axis;
      ls >> name >> type >> parent >> axis(0) >> axis(1) >> axis(2);
      const pin::SE3 placement = read_se3(ls);
      double m, c[3], I[6], arm;
      ls >> m >> c[0] >> c[1] >> c[2];
      for (double &x : I) ls >> x;
      ls >> arm;
      if (ls.fail()) throw std::runtime_error("bad joint line: " + line);
      Eigen::Matrix3d Ic;
      Ic << I[0], I[1], I[3], I[1], I[2], I[4], I[3], I[4], I[5];
      const pin::JointIndex id = add_joint(model, (pin::JointIndex)parent, type, axis, placement, name);
      model.appendBodyToJoint(id, pin::Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]), Ic), pin::SE3::Identity());
      armature.push_back(arm);
    } else if (key == "tip") {
      int parent;
      ls >> parent;
      const pin::SE3 placement = read_se3(ls);
      if (ls.fail()) throw std::runtime_error("bad tip line: " + line);
      mf.tip = model.addFrame(pin::Frame("tip", (pin::JointIndex)parent, placement, pin::FrameType::OP_FRAME));
      have_tip = true;
    } else {
      throw std::runtime_error("unknown record " + key);
    }
  }
  if (!have_tip) throw std::runtime_error("model file has no tip");
  for (size_t i = 0; i < armature.size(); ++i) model.armature[(Eigen::Index)i] = armature[i];
  return mf;
}

}  // namespace peers
