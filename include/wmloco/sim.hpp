#pragma once
/// \file The sim module: the reference rigid-body stepper (`Model` / `Data`, MJCF loader,
/// RNEA / CRBA / ABA, box-terrain contact, PD actuation), the G1 model and `ReferenceSim`, a
/// batched `env::RobotSim`.
#include <wmloco/sim/contact.hpp>
#include <wmloco/sim/dynamics.hpp>
#include <wmloco/sim/g1.hpp>
#include <wmloco/sim/mjcf.hpp>
#include <wmloco/sim/model.hpp>
#include <wmloco/sim/pd.hpp>
#include <wmloco/sim/reference_sim.hpp>
#include <wmloco/sim/spatial.hpp>
#include <wmloco/sim/step.hpp>
