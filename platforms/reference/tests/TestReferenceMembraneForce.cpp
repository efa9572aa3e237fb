#define PLATFORM_NAME "Reference"
#include "MembraneForceTests.h"
