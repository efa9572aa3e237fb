// The OpenMM classes our wrapper refers to, declared just enough for SWIG. Imported (not wrapped): at run
// time they are the classes of Debian's openmm module, whose SWIG type table ours shares.
namespace OpenMM {
class Force {
public:
    virtual ~Force();
};
class Integrator {
public:
    virtual ~Integrator();
};
class Context {
public:
    ~Context();
};
}
