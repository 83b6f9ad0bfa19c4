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

nanobind_add_module(_core NB_STATIC cpp/bindings.cpp cpp/level_qp.cpp)
target_link_libraries(_core PRIVATE proxsuite::proxsuite Eigen3::Eigen)
install(TARGETS _core LIBRARY DESTINATION uvms_wbc)
# The robot models ship inside the package (found by uvms_wbc.model.loader as uvms_wbc/_models).
install(DIRECTORY models/ DESTINATION uvms_wbc/_models)
