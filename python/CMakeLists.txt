# python: the `semsuper` Python module (pybind11 + numpy) over the same libraries as the command
# line. Built into build/python/semsuper/ (importable with PYTHONPATH=build/python) and installed
# into the prefix's site-packages layout (SEMSUPER_PYTHON_INSTALL_DIR).
pybind11_add_module(semsuper_python MODULE NO_EXTRAS src/module.cpp)
set_target_properties(semsuper_python PROPERTIES
  OUTPUT_NAME _semsuper
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/python/semsuper")
target_compile_definitions(semsuper_python PRIVATE SEMSUPER_VERSION="${PROJECT_VERSION}")
target_link_libraries(semsuper_python PRIVATE semsuper::pipeline semsuper::tracker semsuper::io
                      semsuper::synth semsuper::stereo semsuper::eval semsuper_warnings)

# The pure-Python part and the type stubs, copied next to the extension.
set(SEMSUPER_PYTHON_FILES __init__.py __init__.pyi py.typed)
foreach(f ${SEMSUPER_PYTHON_FILES})
  configure_file(semsuper/${f} "${CMAKE_BINARY_DIR}/python/semsuper/${f}" COPYONLY)
endforeach()
# semsuper.segmentation: training and ONNX export of the segmentation networks (PyTorch; pure
# Python, copied the same way).
set(SEMSUPER_SEGMENTATION_FILES __init__.py models.py data.py train.py export.py metrics.py
    compare.py)
foreach(f ${SEMSUPER_SEGMENTATION_FILES})
  configure_file(semsuper/segmentation/${f} "${CMAKE_BINARY_DIR}/python/semsuper/segmentation/${f}"
                 COPYONLY)
endforeach()

# Python3_SITEARCH relative to the interpreter's prefix (Debian: lib/python3/dist-packages).
execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import sys; print(sys.prefix)"
                OUTPUT_VARIABLE _python_prefix OUTPUT_STRIP_TRAILING_WHITESPACE)
file(RELATIVE_PATH _python_site "${_python_prefix}" "${Python3_SITEARCH}")
if(_python_site MATCHES "^\\.\\.")
  set(_python_site "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages")
endif()
set(SEMSUPER_PYTHON_INSTALL_DIR "${_python_site}" CACHE STRING
    "Where `cmake --install` puts the semsuper Python package, relative to the prefix")
# A prefix that is a virtual environment (it holds pyvenv.cfg) gets the package in its own
# site-packages, decided when the install runs: `cmake --install build --component python
# --prefix VENV` serves any venv of the interpreter the module was built for (docs/python.md).
set(_python_dest "${SEMSUPER_PYTHON_INSTALL_DIR}")
if(NOT IS_ABSOLUTE "${SEMSUPER_PYTHON_INSTALL_DIR}")
  set(_python_version "${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}")
  install(CODE "
    set(_semsuper_python_site \"${SEMSUPER_PYTHON_INSTALL_DIR}\")
    if(EXISTS \"\${CMAKE_INSTALL_PREFIX}/pyvenv.cfg\")
      file(STRINGS \"\${CMAKE_INSTALL_PREFIX}/pyvenv.cfg\" _venv_version REGEX \"^version\")
      if(NOT _venv_version MATCHES \"= *${_python_version}(\\\\.|$)\")
        message(FATAL_ERROR \"\${CMAKE_INSTALL_PREFIX} is a virtual environment of another Python \"
          \"(\${_venv_version}); the module is built for ${_python_version} \"
          \"(${Python3_EXECUTABLE}): configure with -DPython3_EXECUTABLE=\${CMAKE_INSTALL_PREFIX}/bin/python\")
      endif()
      set(_semsuper_python_site \"lib/python${_python_version}/site-packages\")
    endif()" COMPONENT python)
  set(_python_dest "\${_semsuper_python_site}")
endif()
install(TARGETS semsuper_python LIBRARY DESTINATION "${_python_dest}/semsuper" COMPONENT python)
list(TRANSFORM SEMSUPER_PYTHON_FILES PREPEND "semsuper/" OUTPUT_VARIABLE _python_sources)
install(FILES ${_python_sources} DESTINATION "${_python_dest}/semsuper" COMPONENT python)
list(TRANSFORM SEMSUPER_SEGMENTATION_FILES PREPEND "semsuper/segmentation/"
     OUTPUT_VARIABLE _segmentation_sources)
install(FILES ${_segmentation_sources} DESTINATION "${_python_dest}/semsuper/segmentation"
        COMPONENT python)
