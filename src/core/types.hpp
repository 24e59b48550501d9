// The fixed-size geometry types every layer shares (SI units: m, rad, N).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace keyhole {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Iso3 = Eigen::Isometry3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

}  // namespace keyhole
