// Cyclone DDS backend: the idlc types are native here.
#include <cstring>
#include <stdexcept>
#include <vector>

#include "dds_backends.hpp"
#include "exo/runtime/clock.hpp"

namespace exo::rt {
namespace {

void check(dds_return_t rc, const char* what) {
  if (rc < 0) throw std::runtime_error(std::string("cyclone: ") + what + ": " + dds_strretcode(rc));
}

dds_qos_t* make_qos(const TopicQos& q) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.history_depth);
  dds_qset_durability(qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL
                                             : DDS_DURABILITY_VOLATILE);
  if (q.deadline_ns > 0) dds_qset_deadline(qos, q.deadline_ns);
  dds_qset_liveliness(qos,
                      q.liveliness_manual_by_topic ? DDS_LIVELINESS_MANUAL_BY_TOPIC
                                                   : DDS_LIVELINESS_AUTOMATIC,
                      q.liveliness_lease_ns > 0 ? q.liveliness_lease_ns : DDS_INFINITY);
  return qos;
}

}  // namespace

std::string cyclone_config_xml(const DiscoveryConfig& d) {
  std::string xml = "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"";
  xml += d.interface_name;
  xml += "\"/></Interfaces>";
  // Unicast discovery says so (loopback has no multicast here, and a lab network may not):
  // Cyclone then neither tries multicast nor warns about it at every start.
  xml += d.multicast ? "<AllowMulticast>spdp,asm</AllowMulticast>" : "<AllowMulticast>false</AllowMulticast>";
  xml += "</General><Discovery><ParticipantIndex>auto</ParticipantIndex>";
  xml += "<MaxAutoParticipantIndex>" + std::to_string(d.max_participants_per_host) +
         "</MaxAutoParticipantIndex><Peers>";
  for (const auto& p : d.peers) xml += "<Peer address=\"" + p + "\"/>";
  xml += "</Peers></Discovery>";
  // A deleted reliable writer waits this long at most for the acknowledgements of its last
  // samples (Cyclone's default is 1 s). At a run's end every service stops at once, so peers that
  // are gone never acknowledge: the default cost about 0.4 s of every run's shutdown, which is a
  // tenth of a short lock-step run. 20 ms is many round trips on loopback or a lab network.
  xml += "<Internal><WriterLingerDuration>20 ms</WriterLingerDuration></Internal>";
  xml += "</Domain></CycloneDDS>";
  return xml;
}

namespace {

class CycloneWriter final : public RawWriter {
 public:
  CycloneWriter(dds_entity_t w, std::string topic) : w_(w), topic_(std::move(topic)) {}
  ~CycloneWriter() override { dds_delete(w_); }
  bool write(const void* sample) noexcept override { return dds_write(w_, sample) >= 0; }
  int32_t matched_readers() const override {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(w_, &st) < 0) return 0;
    return static_cast<int32_t>(st.current_count);
  }
  void assert_liveliness() noexcept override { dds_assert_liveliness(w_); }
  const std::string& topic() const override { return topic_; }

 private:
  dds_entity_t w_;
  std::string topic_;
};

class CycloneReader final : public RawReader {
 public:
  CycloneReader(dds_entity_t subscriber, dds_entity_t topic_entity, std::string topic,
                const dds_topic_descriptor_t& type, const TopicQos& qos, ReaderCallbacks cb)
      : RawReader(topic), topic_(std::move(topic)), cb_(std::move(cb)), cycle_monitor_(qos.cycle_monitor) {
    monitor_.configure(qos.period_ns, qos.deadline_ns);
    // Sized once: take() decodes into this buffer, so a sample never allocates here.
    buffer_.assign(type.m_size + 16, std::byte{0});
    dds_listener_t* l = dds_create_listener(this);
    dds_lset_data_available(l, &CycloneReader::on_data);
    dds_lset_requested_deadline_missed(l, &CycloneReader::on_deadline);
    dds_lset_liveliness_changed(l, &CycloneReader::on_liveliness);
    dds_lset_subscription_matched(l, &CycloneReader::on_matched);
    dds_qos_t* q = make_qos(qos);
    r_ = dds_create_reader(subscriber, topic_entity, q, l);
    dds_delete_qos(q);
    dds_delete_listener(l);
    check(r_, ("create reader " + topic_).c_str());
  }
  ~CycloneReader() override {
    dds_set_listener(r_, nullptr);
    dds_delete(r_);
  }
  int32_t matched_writers() const override {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(r_, &st) < 0) return 0;
    return static_cast<int32_t>(st.current_count);
  }

 private:
  static void on_data(dds_entity_t reader, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    void* samples[1] = {self->buffer_.data()};
    dds_sample_info_t info[1];
    while (dds_take(reader, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data) continue;
      SampleMeta meta{mono_ns()};
      if (self->cycle_monitor_) {
        uint64_t seq = 0;
        std::memcpy(&seq, self->buffer_.data(), sizeof seq);
        self->monitor_.on_arrival(meta.received_mono_ns, seq);
      }
      if (self->cb_.on_sample) self->cb_.on_sample(self->buffer_.data(), meta);
    }
  }
  static void on_deadline(dds_entity_t, const dds_requested_deadline_missed_status_t st,
                          void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    self->deadline_misses_.store(st.total_count, std::memory_order_relaxed);
    if (self->cb_.on_deadline_missed) self->cb_.on_deadline_missed(st.total_count);
  }
  static void on_liveliness(dds_entity_t, const dds_liveliness_changed_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    self->alive_writers_.store(static_cast<int32_t>(st.alive_count), std::memory_order_relaxed);
    if (self->cb_.on_liveliness_changed)
      self->cb_.on_liveliness_changed(static_cast<int32_t>(st.alive_count),
                                      static_cast<int32_t>(st.not_alive_count));
  }
  static void on_matched(dds_entity_t, const dds_subscription_matched_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    if (self->cb_.on_matched) self->cb_.on_matched(static_cast<int32_t>(st.current_count));
  }

  dds_entity_t r_ = 0;
  std::string topic_;
  ReaderCallbacks cb_;
  bool cycle_monitor_;
  std::vector<std::byte> buffer_;
};

class CycloneParticipant final : public Participant {
 public:
  CycloneParticipant(uint32_t domain_id, const DiscoveryConfig& d) {
    const std::string xml = cyclone_config_xml(d);
    domain_ = dds_create_domain(domain_id, xml.c_str());
    // Another participant of this process may have created the domain already.
    if (domain_ < 0 && domain_ != DDS_RETCODE_PRECONDITION_NOT_MET) check(domain_, "create domain");
    pp_ = dds_create_participant(domain_id, nullptr, nullptr);
    check(pp_, "create participant");
    dds_qos_t* q = dds_create_qos();
    if (!d.partitions.empty()) {
      std::vector<const char*> names;
      for (const auto& p : d.partitions) names.push_back(p.c_str());
      dds_qset_partition(q, static_cast<uint32_t>(names.size()), names.data());
    }
    pub_ = dds_create_publisher(pp_, q, nullptr);
    sub_ = dds_create_subscriber(pp_, q, nullptr);
    dds_delete_qos(q);
    check(pub_, "create publisher");
    check(sub_, "create subscriber");
  }
  ~CycloneParticipant() override {
    dds_delete(pp_);
    if (domain_ > 0) dds_delete(domain_);
  }
  Vendor vendor() const override { return Vendor::Cyclone; }

  std::unique_ptr<RawWriter> create_writer(const std::string& topic,
                                           const dds_topic_descriptor_t& type,
                                           const TopicQos& qos) override {
    dds_entity_t t = topic_for(topic, type);
    dds_qos_t* q = make_qos(qos);
    dds_entity_t w = dds_create_writer(pub_, t, q, nullptr);
    dds_delete_qos(q);
    check(w, ("create writer " + topic).c_str());
    return std::make_unique<CycloneWriter>(w, topic);
  }

  std::unique_ptr<RawReader> create_reader(const std::string& topic,
                                           const dds_topic_descriptor_t& type,
                                           const TopicQos& qos, ReaderCallbacks cb) override {
    dds_entity_t t = topic_for(topic, type);
    return std::make_unique<CycloneReader>(sub_, t, topic, type, qos, std::move(cb));
  }

 private:
  dds_entity_t topic_for(const std::string& name, const dds_topic_descriptor_t& type) {
    dds_entity_t t = dds_create_topic(pp_, &type, name.c_str(), nullptr, nullptr);
    check(t, ("create topic " + name).c_str());
    return t;
  }
  dds_entity_t domain_ = 0;
  dds_entity_t pp_ = 0;
  dds_entity_t pub_ = 0;
  dds_entity_t sub_ = 0;
};

}  // namespace

std::unique_ptr<Participant> make_cyclone_participant(uint32_t domain_id,
                                                      const DiscoveryConfig& d) {
  return std::make_unique<CycloneParticipant>(domain_id, d);
}

}  // namespace exo::rt
