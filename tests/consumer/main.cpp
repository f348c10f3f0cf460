#include <pvcoat/pvcoat.hpp>

int main() {
  const pvcoat::allocation::Mixer<float> mixer;
  pvcoat::allocation::MixerOutput<float> out;
  return mixer.mix(15.3f, pvcoat::Vector3<float>::Zero(), out) == pvcoat::Status::kOk ? 0 : 1;
}
