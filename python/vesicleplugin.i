%module(package="openmmvesicle") vesicleplugin

%begin %{
// Accept numpy integers (and anything with __index__) where C++ takes an int.
#define SWIG_PYTHON_CAST_MODE
%}

%import(module="openmm.openmm") "openmm_bases.i"

%include "std_string.i"
%include "std_vector.i"
%include "typemaps.i"

%{
#include "MembraneForce.h"
#include "openmm/OpenMMException.h"
#include <stdexcept>

// C++ exceptions become openmm.OpenMMException, the class Debian's openmm module raises.
static PyObject* vesicleExceptionClass() {
    static PyObject* cls = nullptr;
    if (cls == nullptr) {
        PyObject* module = PyImport_ImportModule("openmm");
        if (module != nullptr) {
            cls = PyObject_GetAttrString(module, "OpenMMException");
            Py_DECREF(module);
        }
        if (cls == nullptr) {
            PyErr_Clear();
            cls = PyExc_Exception;
        }
    }
    return cls;
}
%}

%exception {
    try {
        $action
    } catch (std::exception& e) {
        PyErr_SetString(vesicleExceptionClass(), e.what());
        SWIG_fail;
    }
}

namespace std {
%template(IntVector) vector<int>;
}

%ignore VesiclePlugin::MembraneForce::MembraneParameters;
%ignore VesiclePlugin::MembraneForce::TriangleInfo;
%ignore VesiclePlugin::MembraneForce::createImpl;

%apply int& OUTPUT { int& p1, int& p2, int& p3, int& membrane };
%apply double& OUTPUT { double& energy, double& lmin, double& lc1, double& lc0, double& lmax, double& b };
%apply double& OUTPUT { double& kA, double& A0, double& kV, double& V0 };

%pythonbegin %{
def _value(x, unitName):
    """The number of an openmm.unit.Quantity in the given OpenMM unit, or x itself if it is a plain number."""
    if hasattr(x, "value_in_unit"):
        import openmm.unit as u
        return x.value_in_unit(eval(unitName, vars(u)))
    return x
%}

// Quantities are accepted wherever a number with a unit is expected, as in OpenMM's own wrappers.
%pythonprepend VesiclePlugin::MembraneForce::setBendingRigidity %{
    kappa = _value(kappa, "kilojoule_per_mole")
%}
%pythonprepend VesiclePlugin::MembraneForce::setTetherParameters %{
    energy = _value(energy, "kilojoule_per_mole")
    lmin, lc1, lc0, lmax, b = (_value(x, "nanometer") for x in (lmin, lc1, lc0, lmax, b))
%}
%pythonprepend VesiclePlugin::MembraneForce::setAreaConstraint %{
    kA, A0 = _value(kA, "kilojoule_per_mole/nanometer**2"), _value(A0, "nanometer**2")
%}
%pythonprepend VesiclePlugin::MembraneForce::setVolumeConstraint %{
    kV, V0 = _value(kV, "kilojoule_per_mole/nanometer**3"), _value(V0, "nanometer**3")
%}

#define OPENMM_EXPORT
%include "MembraneForce.h"

%extend VesiclePlugin::MembraneForce {
    static VesiclePlugin::MembraneForce& _cast(OpenMM::Force& force) {
        VesiclePlugin::MembraneForce* f = dynamic_cast<VesiclePlugin::MembraneForce*>(&force);
        if (f == nullptr)
            throw OpenMM::OpenMMException("MembraneForce.cast: this Force is not a MembraneForce");
        return *f;
    }
    /** Whether an openmm.Force is a MembraneForce. */
    static bool isinstance(OpenMM::Force& force) {
        return dynamic_cast<VesiclePlugin::MembraneForce*>(&force) != nullptr;
    }
    %pythoncode %{
    @staticmethod
    def cast(force):
        """Cast an openmm.Force (from System.getForce or XmlSerializer.deserialize) to a MembraneForce.

        The result refers to the same C++ object and keeps the given Python object alive."""
        result = MembraneForce._cast(force)
        result._castFrom = force
        return result

    def __copy__(self):
        return self.__deepcopy__(None)

    def __deepcopy__(self, memo):
        import openmm
        return MembraneForce.cast(openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(self)))
    %}
}

%extend VesiclePlugin::MembraneMeasurements {
    %pythoncode %{
    def asdict(self):
        """The measurements as a dict (nm^2, nm^3, kJ/mol)."""
        return {name: getattr(self, name) for name in ("area", "volume", "tetherEnergy", "repulsionEnergy",
                                                       "bendingEnergy", "areaEnergy", "volumeEnergy")}

    def __repr__(self):
        return "MembraneMeasurements(%s)" % ", ".join("%s=%g" % item for item in self.asdict().items())
    %}
}
