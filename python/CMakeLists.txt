# The `keyhole` Python package: pybind11 from Debian (pybind11-dev), built against
# Debian's own interpreter (/usr/bin/python3, which sees python3-numpy and
# python3-pytest) whatever python3 is first on PATH. The package lands in
# build/python/keyhole: PYTHONPATH=build/python python3 -c "import keyhole".
set(KEYHOLE_PYTHON "/usr/bin/python3" CACHE FILEPATH "The interpreter the Python package is built for")
set(Python_EXECUTABLE ${KEYHOLE_PYTHON})
# GLOBAL: the benchmarks embed the same interpreter (pybind11::embed)
find_package(Python 3.9 COMPONENTS Interpreter Development.Module Development.Embed QUIET GLOBAL)
find_package(pybind11 2.6 CONFIG QUIET GLOBAL)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "keyhole: Python package not built (needs ${KEYHOLE_PYTHON} and pybind11-dev)")
  set(KEYHOLE_HAVE_PYTHON OFF PARENT_SCOPE)
  return()
endif()
set(KEYHOLE_HAVE_PYTHON ON PARENT_SCOPE)
set(KEYHOLE_PYTHON_EXE ${Python_EXECUTABLE} PARENT_SCOPE)
# the interpreter's version the extension is built for (the .deb depends on it)
set(KEYHOLE_PYTHON_ABI ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR} PARENT_SCOPE)
set(KEYHOLE_PYTHON_ABI_MAJOR ${Python_VERSION_MAJOR} PARENT_SCOPE)
set(KEYHOLE_PYTHON_ABI_MINOR ${Python_VERSION_MINOR} PARENT_SCOPE)
message(STATUS "keyhole: Python package for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(KEYHOLE_PY_DIR ${CMAKE_BINARY_DIR}/python/keyhole)
set(KEYHOLE_PY_DIR ${KEYHOLE_PY_DIR} PARENT_SCOPE)
pybind11_add_module(keyhole_python src/module.cpp)
set_target_properties(keyhole_python PROPERTIES OUTPUT_NAME _keyhole LIBRARY_OUTPUT_DIRECTORY ${KEYHOLE_PY_DIR})
target_link_libraries(keyhole_python PRIVATE keyhole_core)
# the pure-Python part of the package, copied beside the extension
foreach(f __init__.py env.py)
  configure_file(keyhole/${f} ${KEYHOLE_PY_DIR}/${f} COPYONLY)
endforeach()

# installed into Debian's python3 (its dist-packages under the prefix: /usr/lib/python3/
# dist-packages for the .deb), importable without PYTHONPATH
set(KEYHOLE_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where the Python package is installed, relative to the prefix")
install(TARGETS keyhole_python LIBRARY DESTINATION ${KEYHOLE_PYTHON_INSTALL_DIR}/keyhole COMPONENT runtime)
install(FILES keyhole/__init__.py keyhole/env.py DESTINATION ${KEYHOLE_PYTHON_INSTALL_DIR}/keyhole
        COMPONENT runtime)
