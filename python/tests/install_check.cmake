# cmake -P script (python/tests/CMakeLists.txt, test python_install): installs the component
# "python" of BUILD_DIR into PREFIX and imports localsigma from PREFIX/SITE alone (the build
# tree is not on the path; the working directory is PREFIX).
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --component python --prefix ${PREFIX}
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install --component python failed (${rc})")
endif()
set(_code "import localsigma, os; p = os.path.realpath(localsigma.__file__); \
assert p.startswith(os.path.realpath('${PREFIX}/${SITE}')), p; \
m = localsigma.material({'type': 'beckmann_ndf', 'alpha': 0.2}); \
r = m.local_sigma([0.3, 0.1, 1.0], [-0.2, 0.25, 1.0]); \
assert abs(float(r.sigma) - 0.2) < 1e-9, r.sigma; print('installed at', p)")
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH PYTHONPATH=${PREFIX}/${SITE}
  ${PYTHON} -c "${_code}" WORKING_DIRECTORY ${PREFIX} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "import from the installed package failed (${rc})")
endif()
