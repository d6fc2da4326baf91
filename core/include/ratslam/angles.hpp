// The engine's one definition of pi (the pose cells' ring, headings, the
// views' relative headings and the merge transforms all wrap on it).
#pragma once

namespace ratslam {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;

double wrap_angle(double a);  // to (-pi, pi] (experience_map.cpp)

}  // namespace ratslam
