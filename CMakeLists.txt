# The compiled core uvms_wbc._core, built by scikit-build-core (`pip install .`).
#
# Headers come from wheels: ProxSuite's (dense solver, header-only) from the `proxsuite` wheel and
# Eigen's from `cmeel-eigen`, both under the `cmeel.prefix` folder of the build environment.
cmake_minimum_required(VERSION 3.18...3.31)
project(uvms_wbc_core LANGUAGES NONE)

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR
    "uvms_wbc: building the compiled core (uvms_wbc._core) needs a C++17 compiler (g++ >= 9 or clang >= 10) "
    "and none was found. Install one (Debian/Ubuntu: `apt-get install g++`) or point CXX at it, then rerun "
    "`pip install .`.")
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)

# Every cmeel.prefix on the build interpreter's path (the isolated build environment's first).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys; print(';'.join(p for p in (os.path.join(d, 'cmeel.prefix') for d in sys.path if d) if os.path.isdir(p)))"
  OUTPUT_VARIABLE UVMS_CMEEL_PREFIXES OUTPUT_STRIP_TRAILING_WHITESPACE)
list(PREPEND CMAKE_PREFIX_PATH ${UVMS_CMEEL_PREFIXES})
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(proxsuite 0.7 CONFIG REQUIRED COMPONENTS proxsuite)

# NOMINSIZE: nanobind's default -Os made the QPs ~1.8x slower than ProxSuite's own wheel.
nanobind_add_module(_core NB_STATIC NOMINSIZE cpp/bindings.cpp cpp/level_qp.cpp cpp/linalg.cpp cpp/held_rows.cpp
  cpp/qp_pool.cpp cpp/chain.cpp cpp/cascade.cpp cpp/active_set.cpp)
target_link_libraries(_core PRIVATE proxsuite::proxsuite Eigen3::Eigen)
# Our choice: compile for the building machine's instruction set (pip builds from source where it installs).
# ProxSuite's Python wheel picks its AVX2/AVX-512 build at run time; without these flags Eigen falls back to
# SSE2 and the compiled QPs ran ~25 % slower than the wheel's. The module links no Eigen-based library, so
# its flags cannot clash with another library's memory layouts. -DUVMS_WBC_NATIVE=OFF for a portable build.
option(UVMS_WBC_NATIVE "compile the core with -march=native" ON)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native UVMS_WBC_HAS_MARCH_NATIVE)
if(UVMS_WBC_NATIVE AND UVMS_WBC_HAS_MARCH_NATIVE)
  target_compile_options(_core PRIVATE -march=native)
endif()
install(TARGETS _core LIBRARY DESTINATION uvms_wbc)

# The compiled plant uvms_wbc._sim: dynamics on Pinocchio's C++ API (the `pin` wheel's headers and its
# precompiled library), plant step, velocity controller, thrust allocation, the 1 kHz inner loop, the paper's
# camera observation (cpp/sim/camera.cpp, Eigen only) and the record's level residuals. Pinocchio's
# algorithm headers are in cpp/sim/dynamics.cpp only and its serialization in cpp/sim/model_io.cpp (the two
# heavy translation units). No -march=native here: the module shares Eigen objects with the wheel's library,
# which was built without it, and mixed SIMD flags can change their memory layout.
find_package(pinocchio 4.1.0 EXACT CONFIG REQUIRED)
nanobind_add_module(_sim NB_STATIC NOMINSIZE cpp/sim/bindings_sim.cpp cpp/sim/bindings_camera.cpp
  cpp/sim/bindings_levels.cpp cpp/sim/bindings_frames.cpp cpp/sim/dynamics.cpp cpp/sim/model_io.cpp cpp/sim/plant.cpp
  cpp/sim/velocity_controller.cpp cpp/sim/allocation.cpp cpp/sim/inner_loop.cpp cpp/sim/camera.cpp
  cpp/sim/task_levels.cpp)
target_link_libraries(_sim PRIVATE pinocchio::pinocchio_default Eigen3::Eigen)
# Pinocchio's libraries from the environment the module is installed in (site-packages/cmeel.prefix/lib),
# without importing `pinocchio` first.
set_target_properties(_sim PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_RPATH_USE_ORIGIN ON)
install(TARGETS _sim LIBRARY DESTINATION uvms_wbc)
# A build for finding memory errors and undefined behaviour in the compiled modules (not for use): both
# modules with AddressSanitizer and UndefinedBehaviorSanitizer. Python must load the ASan runtime first
# (LD_PRELOAD); .ci/sanitize builds this, stages it and runs a part of the fast test subset under it.
option(UVMS_WBC_SANITIZE "build _core and _sim with -fsanitize=address,undefined" OFF)
if(UVMS_WBC_SANITIZE)
  foreach(target _core _sim)
    # nonnull-attribute recoverable, so that .ci/ubsan.supp can suppress nanobind's memcpy(NULL, NULL, 0) (only
    # a recoverable check can be suppressed); every other report still stops the run
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined -fsanitize-recover=nonnull-attribute)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endforeach()
  # Under -fsanitize=address Eigen switches to its own aligned allocator (EIGEN_MALLOC_ALREADY_ALIGNED 0, which
  # stores an offset before each block), while the wheel's Pinocchio library, built without it, allocates its
  # Eigen members with plain malloc: a block made by one and freed by the other is a false heap-buffer-overflow.
  # glibc's malloc aligns to 16 bytes, which is _sim's Eigen alignment (no -march=native), so keep plain malloc.
  target_compile_definitions(_sim PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
# The robot models and the example scripts (and the example plugin's scenario file) ship inside the package
# (found as uvms_wbc/_models by uvms_wbc.package_data and as uvms_wbc/_examples by `uvms-wbc examples`).
install(DIRECTORY models/ DESTINATION uvms_wbc/_models)
install(DIRECTORY examples/ DESTINATION uvms_wbc/_examples FILES_MATCHING PATTERN "*.py" PATTERN "*.toml")
