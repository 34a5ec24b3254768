#pragma once
// The whole calibration library: models, fits, validation and the paper's own numbers.
#include "hb/calib/calibration.hpp"
#include "hb/calib/design.hpp"
#include "hb/calib/fit.hpp"
#include "hb/calib/paper_data.hpp"
#include "hb/calib/step_stats.hpp"
#include "hb/calib/tempco.hpp"
#include "hb/calib/types.hpp"
#include "hb/calib/validation.hpp"
