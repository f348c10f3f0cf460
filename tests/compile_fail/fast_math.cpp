// Must not compile: -ffast-math assumes no NaN or infinity, and pvcoat's
// input checks depend on both (core/finite.hpp refuses the build).
#include "pvcoat/pvcoat.hpp"

int main() { return pvcoat::is_finite(1.0) ? 0 : 1; }
