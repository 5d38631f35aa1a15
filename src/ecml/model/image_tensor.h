#pragma once
/// The one conversion between ecml's images and the networks' tensors.
#include <torch/torch.h>

#include "ecml/core/image.h"

namespace ecml::model {

/// An Image (C x H x W floats) as a float tensor [C, H, W] (a copy, on the CPU).
torch::Tensor ImageToTensor(const Image& image);

}  // namespace ecml::model
