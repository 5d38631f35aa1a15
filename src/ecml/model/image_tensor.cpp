#include "ecml/model/image_tensor.h"

namespace ecml::model {

torch::Tensor ImageToTensor(const Image& image) {
  return torch::from_blob(const_cast<float*>(image.data.data()), {image.channels, image.height, image.width},
                          torch::kFloat32)
      .clone();
}

}  // namespace ecml::model
