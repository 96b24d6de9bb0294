#pragma once
// The MuJoCo locomotion environments (HalfCheetah, Hopper, Walker2d; Gym v3 semantics). Needs
// MuJoCo 2.2 (<mujoco/mujoco.h>, libmujoco); with CMake, link sdv::mujoco, which also tells the
// environments where the bundled MJCF models are (see sdv/envs/mujoco/assets.hpp).
#include <sdv/envs/mujoco/half_cheetah.hpp>
#include <sdv/envs/mujoco/hopper.hpp>
#include <sdv/envs/mujoco/terminations.hpp>
#include <sdv/envs/mujoco/walker2d.hpp>
