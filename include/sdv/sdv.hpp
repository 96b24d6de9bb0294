#pragma once
// Convenience header: everything in sdv that needs only Eigen.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/nn/activation.hpp>
#include <sdv/nn/adam.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/nn/polyak.hpp>
#include <sdv/models/gaussian_mlp.hpp>
