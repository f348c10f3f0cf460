// Runs the float and double builds of noexcept_build.cpp. Exit status 0 when
// both hovered: drift below 1 mm over 1 s (float rounding of g and k_f w^2 at
// hover leaves ~1e-6 m/s^2 of residual acceleration, 1e-6 m over 1 s).
float noexcept_hover_drift_float();
float noexcept_hover_drift_double();

int main() {
  const float f = noexcept_hover_drift_float();
  const float d = noexcept_hover_drift_double();
  return (f >= 0.0f && f < 1e-3f && d >= 0.0f && d < 1e-3f) ? 0 : 1;
}
