// SPDX-License-Identifier: Apache-2.0
// divebuddy-study: the simulated user study of thesis §8.2 (docs/user-study.md).  Everything is in
// the library (vision/user_study.h, study_main), so the tests run the same code.
#include "../user_study.h"

int main(int argc, char **argv)
{
	return db::vision::study_main(argc, argv);
}
