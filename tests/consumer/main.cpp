// A program outside sdv that uses it as a user would: include, build a model, take a step.
#include <sdv/sdv.hpp>
#include <iostream>

int main() {
  sdv::Rng rng(1);
  auto net = sdv::nn::Mlp<float>::make(3, 8, 2, 2, sdv::nn::Activation::Swish);
  net.init_pytorch_default(rng);
  sdv::nn::Mlp<float>::Workspace ws;
  sdv::Matrix<float> x = sdv::Matrix<float>::Random(3, 4);
  const auto& y = net.forward(ws, x);
  net.backward(ws, sdv::Matrix<float>::Ones(2, 4), sdv::nn::ParamGrad::Overwrite);
  sdv::nn::Adam<float> adam(net.num_params(), {});
  adam.step(net.params(), net.grads());
  std::cout << "consumer ok " << y.rows() << "x" << y.cols() << "\n";
  return y.allFinite() ? 0 : 1;
}
