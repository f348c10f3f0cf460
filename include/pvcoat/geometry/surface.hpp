// pvcoat/geometry/surface.hpp — the Surface concept: what aero (compensation)
// and sim (the plant's ground effect) need to know about the panels below.
//
// Surface concept — a type Sf provides
//   using Scalar = float or double;
//   int panel_count() const;                             number of valid panels
//   const geometry::Panel<Scalar>& panel(int k) const;   0 <= k < panel_count()
// Panel (one panel), PanelArray (a bounded row of panels) and NoSurface (none)
// model it. Consumers combine per-panel heights and overlaps themselves, so
// each can clip or weight them in its own way (see aero/ and sim/).
#pragma once

#include <type_traits>
#include <utility>

#include "pvcoat/geometry/panel.hpp"

namespace pvcoat::geometry {

namespace detail {
template <typename Sf, typename = void>
struct is_surface : std::false_type {};
template <typename Sf>
struct is_surface<
    Sf, std::void_t<typename Sf::Scalar,
                    std::enable_if_t<std::is_same<decltype(std::declval<const Sf&>().panel_count()),
                                                  int>::value>,
                    std::enable_if_t<std::is_same<
                        decltype(std::declval<const Sf&>().panel(0)),
                        const Panel<typename Sf::Scalar>&>::value>>> : std::true_type {};
}  // namespace detail

template <typename Sf>
constexpr bool is_surface_v = detail::is_surface<Sf>::value;

/// The "none" surface: no panel anywhere, so no ground effect.
template <typename Scalar_>
struct NoSurface {
  using Scalar = Scalar_;
  int panel_count() const { return 0; }
  const Panel<Scalar>& panel(int) const { return empty_; }

 private:
  Panel<Scalar> empty_{};
};

static_assert(is_surface_v<Panel<float>> && is_surface_v<Panel<double>>,
              "Panel must model the Surface concept");
static_assert(is_surface_v<NoSurface<float>> && is_surface_v<NoSurface<double>>,
              "NoSurface must model the Surface concept");

}  // namespace pvcoat::geometry
