# The Python module `regrasp` (REGRASP_BUILD_PYTHON): build/python/regrasp.<abi>.so, so that
# `PYTHONPATH=build/python python3 -c "import regrasp"` works after tools/run or tools/test.
# Debian's interpreter (/usr/bin/python3, with python3-numpy and python3-pytest) unless
# Python_EXECUTABLE is given.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
set(REGRASP_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the module's interpreter (its tests run on it)")
pybind11_add_module(regrasp_python regrasp_python.cpp)
set_target_properties(regrasp_python PROPERTIES OUTPUT_NAME regrasp
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(regrasp_python PRIVATE regrasp::core regrasp::planner regrasp::physics)
target_compile_options(regrasp_python PRIVATE -Wall -Wextra)
