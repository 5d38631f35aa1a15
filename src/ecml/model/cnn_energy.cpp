#include "ecml/model/cnn_energy.h"

namespace ecml::model {

std::vector<int64_t> CnnEnergyOptions::down_widths() const {
  std::vector<int64_t> widths;
  for (int64_t i = 0; i < num_down(); ++i) widths.push_back(base_channels() << i);
  return widths;
}

CnnResBlockImpl::CnnResBlockImpl(int64_t channels_, bool relu_out_) : channels(channels_), relu_out(relu_out_) {
  reset();
}

void CnnResBlockImpl::reset() {
  auto options = torch::nn::Conv2dOptions(channels, channels, 3).padding(1);
  conv1 = register_module("conv1", torch::nn::Conv2d(options));
  conv2 = register_module("conv2", torch::nn::Conv2d(options));
  for (auto* conv : {&conv1, &conv2}) {
    torch::nn::init::kaiming_normal_((*conv)->weight, 0.0, torch::kFanIn, torch::kReLU);
    torch::nn::init::zeros_((*conv)->bias);
  }
  // Residual branches start small so that six blocks keep the activations' scale.
  torch::NoGradGuard no_grad;
  conv2->weight.mul_(0.1);
}

torch::Tensor CnnResBlockImpl::forward(const torch::Tensor& x) {
  auto y = x + conv2(torch::relu(conv1(x)));
  return relu_out ? torch::relu(y) : y;
}

CnnEnergyImpl::CnnEnergyImpl(CnnEnergyOptions options_) : options(std::move(options_)) { reset(); }

void CnnEnergyImpl::reset() {
  TORCH_CHECK(options.num_down() >= 1, "ECML-CNN needs at least one down-conv");
  down.clear();
  int64_t in = options.in_channels();
  const auto widths = options.down_widths();
  for (size_t i = 0; i < widths.size(); ++i) {
    auto conv = torch::nn::Conv2d(torch::nn::Conv2dOptions(in, widths[i], 4).stride(2).padding(1));
    down.push_back(register_module("down" + std::to_string(i), conv));
    torch::nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanIn, torch::kReLU);
    torch::nn::init::zeros_(conv->bias);
    in = widths[i];
  }
  blocks = register_module("blocks", torch::nn::Sequential());
  for (int64_t i = 0; i < options.num_blocks(); ++i)
    blocks->push_back(CnnResBlock(in, options.final_relu() || i + 1 < options.num_blocks()));
}

torch::Tensor CnnEnergyImpl::forward_from_first_conv(const torch::Tensor& conv1_out) {
  auto x = torch::relu(conv1_out);
  for (size_t i = 1; i < down.size(); ++i) x = torch::relu(down[i](x));
  return blocks->forward(x).mean({1, 2, 3});
}

torch::Tensor CnnEnergyImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 4 && x.size(1) == options.in_channels(), "ECML-CNN expects [B, ",
              options.in_channels(), ", d, d], got ", x.sizes());
  return forward_from_first_conv(down[0](x));
}

}  // namespace ecml::model
