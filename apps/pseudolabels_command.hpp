// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "aonav/distill/labelling_run.hpp"

namespace aonav::apps {

/// `aonav pseudolabels`: distill::runPseudolabels, its JSON answer on stdout; exit 2 after it when
/// scenes of a dataset could not be labelled. @throws InvalidArgument.
int runPseudolabels(const distill::PseudolabelsOptions& options);

}  // namespace aonav::apps
