#define PLATFORM_NAME "Reference"
#include "MembraneForceTests.h"
#include "MPCDIntegratorTests.h"
