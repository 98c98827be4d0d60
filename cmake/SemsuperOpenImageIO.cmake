# OpenImageIO as the imported target semsuper::OpenImageIO, found through its pkg-config file.
#
# Not through its CMake package: Debian 12's OpenImageIOTargets.cmake checks for the tool binaries
# (iconvert, oiiotool, ...) that come with openimageio-tools, which libopenimageio-dev only
# recommends, so configure fails on a machine installed with --no-install-recommends; and it loads
# Imath's package, whose PyImath target names a Python library Debian ships separately (the
# "Imath::PyImath_Python3_11 references the file ... but this file does not exist" warning).
# OpenImageIO.pc comes with libopenimageio-dev itself and needs neither. Used by the build and by
# the installed semsuperConfig.cmake (semsuper_io is static, so its users link OpenImageIO too).
include_guard(GLOBAL)
if(NOT TARGET semsuper::OpenImageIO)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SEMSUPER_OIIO REQUIRED IMPORTED_TARGET OpenImageIO>=2.2)
  add_library(semsuper::OpenImageIO INTERFACE IMPORTED)
  set_target_properties(semsuper::OpenImageIO PROPERTIES INTERFACE_LINK_LIBRARIES PkgConfig::SEMSUPER_OIIO)
endif()
